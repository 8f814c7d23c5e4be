"""Draw speed, acceleration and inertial specific power for the three mode models.

Trapezoid (constant acceleration), Hill (n = 1) and Calibrated Hill (n = 0.3)
for one 0 → 90 → 0 km/h mode at 2.5 m/s² over 800 m, as in thesis Figures
1.6 and 1.10. Run ``python docs/plot_speed_models.py``; writes
``docs/speed_models.png``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from app.synthesis import DriverModel, synthesize_mode

OUT = Path(__file__).with_name("speed_models.png")


def main() -> None:
    accel = 2.5
    models = {
        "Trapezoid": DriverModel.trapezoid(accel),
        "Hill (n = 1)": DriverModel.hill(accel),
        "Calibrated Hill (n = 0.3)": DriverModel.calibrated_hill(accel),
    }
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for label, driver in models.items():
        prof = synthesize_mode(800.0, 90 / 3.6, driver, dt_s=0.02)
        axes[0].plot(prof.t_s, prof.v_mps * 3.6, label=f"{label}: {prof.duration_s:.1f} s")
        axes[1].plot(prof.t_s, prof.a_mps2, label=label)
        axes[2].plot(prof.t_s, prof.isp_m2ps3, label=label)
    axes[0].set_ylabel("speed (km/h)")
    axes[1].set_ylabel("acceleration (m/s²)")
    axes[2].set_ylabel("ISP v·a (m²/s³)")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title("0 → 90 → 0 km/h over 800 m, peak acceleration 2.5 m/s²")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="center", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
