"""Grade energy of a synthesized profile is exact whatever the sampling step.

Hand calculation: a 1588 kg car climbing +6 % for 200 m then descending −4 %
for 300 m rises 200·0.06/sqrt(1.0036) − 300·0.04/sqrt(1.0016) = −0.0148 m net;
the grade energy is m·g·Δh (potential energy is a state function), so it
must not depend on where the samples fall across the change of grade.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.energy import load_vehicle
from app.energy.tractive import Steps, tractive_energy
from app.synthesis import DriverModel, Segment, synthesize_route


@pytest.mark.parametrize("dt_s", [0.02, 0.1, 0.37])
def test_grade_energy_is_m_g_delta_h(dt_s):
    veh = load_vehicle("leaf-2013")
    segs = [Segment(200.0, 15.0, grade=0.06), Segment(300.0, 15.0, grade=-0.04)]
    prof = synthesize_route(segs, DriverModel(2.5), dt_s=dt_s)
    dh = 200 * 0.06 / math.sqrt(1 + 0.06**2) - 300 * 0.04 / math.sqrt(1 + 0.04**2)
    assert prof.elevation_m[-1] == pytest.approx(dh, abs=1e-9)
    energy, _ = tractive_energy(Steps.from_profile(prof), veh.glider)
    # Steps integrate m·g·sinβ·v̄·dt; v̄·dt is the step's distance to O(dt³).
    expected = veh.glider.mass_kg * 9.80665 * dh
    assert energy.grade_j == pytest.approx(expected, abs=abs(expected) * 1e-3 + 5.0)


def test_profile_without_elevation_keeps_the_mean_grade():
    t = np.arange(0.0, 10.0, 1.0)
    from app.profile import SpeedProfile

    prof = SpeedProfile.from_speed_trace(t, np.full_like(t, 10.0), grade=0.02)
    assert prof.elevation_m is None
    assert np.allclose(Steps.from_profile(prof).grade, 0.02)
