"""Physics checks of the energy models, each with the source of its expected number."""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import (
    evaluate,
    load_cycle,
    load_vehicle,
    predictive_power_w,
    tractive_power_w,
    with_predictive_form,
)
from app.energy.analysis import (
    THESIS_BASIS,
    accessory_battery_w,
    cruise_efficiency,
    mode_matrix,
    state_efficiencies,
)
from app.energy.study505 import synthesize_505
from app.energy.vehicle import G_MPS2
from app.profile import SpeedProfile
from app.synthesis import (
    DriverModel,
    Segment,
    solve_cruise_speed,
    synthesize_mode,
    synthesize_route,
)

LEAF = load_vehicle("leaf-2013")
LEAF_THESIS = with_predictive_form(LEAF, "thesis")
"""The Leaf with the thesis's predictive form (Eq. 2-22), the baseline the catalogue's loss
form replaced (docs/energy.md); the thesis reproductions use it."""


def test_catalogue_lists_three_vehicles_with_sources():
    from app.energy import list_vehicles

    assert list_vehicles() == ["bolt-2017", "leaf-2013", "zoe-2022"]
    # the loader refuses a number without a source; check the files kept them all
    for name in list_vehicles():
        data = load_vehicle(name).parameters

        def walk(node, path=name):
            if isinstance(node, dict) and "value" in node:
                assert node.get("source"), path
                assert "unit" in node, path
            elif isinstance(node, dict):
                for k, v in node.items():
                    walk(v, f"{path}.{k}")

        walk(data)


def test_zoe_numbers_are_fastsims():
    """The Zoe file copies FASTSim 3.1's bundled vehicle (the issue's source)."""
    import fastsim

    fs = fastsim.Vehicle.from_resource("2022_Renault_Zoe_ZE50_R135.yaml").to_dict()
    zoe = load_vehicle("zoe-2022")
    ch = fs["chassis"]
    assert zoe.glider.mass_kg == fs["mass_kilograms"]
    assert zoe.glider.c2_n_per_mps2 == pytest.approx(
        0.5 * 1.2 * ch["drag_coef"] * ch["frontal_area_square_meters"]
    )
    assert zoe.glider.c0_n == pytest.approx(fs["mass_kilograms"] * G_MPS2 * ch["wheel_rr_coef"])
    assert zoe.accessory_w == fs["pwr_aux_base_watts"]
    em = fs["pt_type"]["BEV"]["em"]
    table = em["eff_interp_achieved"]["data"]
    assert list(zoe.motor.eff_values) == pytest.approx(table["values"]["data"])
    assert list(zoe.motor.eff_power_frac) == pytest.approx(table["grid"][0]["data"])
    assert zoe.motor.max_power_w == em["pwr_out_max_watts"]


def test_steady_wheel_power_by_hand():
    """20 m/s level, Leaf: F = 142.306 + 0.70904·20 + 0.48131·400 = 349.011 N → 6980.2 W (hand)."""
    p = tractive_power_w(20.0, 0.0, 0.0, LEAF.glider)
    assert float(p) == pytest.approx(6980.2, abs=0.5)


@pytest.mark.parametrize(("accel", "expected_kj"), [(1.5, 110.4), (3.5, 93.4)])
def test_constrained_mode_wheel_energy_thesis_pair(accel, expected_kj):
    """Thesis §1.7 (docs/model.md §1): d = 398.66 m, T = 35.49 s; net 110.4 kJ at 1.5 m/s²,
    93.4 kJ at 3.5."""
    drv = DriverModel(accel)
    prof = synthesize_mode(398.66, solve_cruise_speed(398.66, 35.49, drv), drv, dt_s=0.1)
    assert evaluate(prof, LEAF).tractive.net_j / 1e3 == pytest.approx(expected_kj, abs=0.15)


def test_closed_loop_grade_energy_sums_to_zero():
    """Constant 15 m/s over +4 % then −4 % of equal length: ∑ m·g·sinβ·v·dt = m·g·Δh = 0."""
    t = np.arange(2000) * 0.1  # 1000 samples up, 1000 down
    grade = np.where(np.arange(2000) < 1000, 0.04, -0.04)
    prof = SpeedProfile.from_speed_trace(t, np.full(t.size, 15.0), grade)
    e = evaluate(prof, LEAF).tractive
    assert abs(e.grade_j) < 1e-6 * LEAF.glider.mass_kg * G_MPS2 * 0.04 * 1500
    assert abs(e.inertia_j) < 1e-6


def test_regeneration_never_exceeds_energy_released():
    """Downhill stop-to-stop mode: battery energy recovered ≤ ½·m_i·v_peak² + m·g·Δh released."""
    drv = DriverModel(2.5)
    prof = synthesize_route([Segment(800.0, 70 / 3.6, grade=-0.06, stop_at_end=True)], drv)
    r = evaluate(prof, LEAF)
    recovered = -np.minimum(r.trace.terminal_w - LEAF.accessory_w, 0.0) @ r.steps.dt_s
    drop_m = 800.0 * 0.06 / np.sqrt(1 + 0.06**2)
    released = (
        0.5 * LEAF.glider.inertial_mass_kg * (70 / 3.6) ** 2 + LEAF.glider.mass_kg * G_MPS2 * drop_m
    )
    assert 0 < recovered < released
    # and the brake energy the wheels give up is also bounded by it
    assert -r.tractive.brake_j <= released


def test_terminal_exceeds_tractive_while_propelling():
    """Losses are positive: traction terminal power ≥ wheel power at every propelling step."""
    for name in ("leaf-2013", "zoe-2022", "bolt-2017"):
        veh = load_vehicle(name)
        r = evaluate(load_cycle("udds"), veh)
        prop = r.trace.wheel_w > 0
        assert np.all(r.trace.terminal_w[prop] - veh.accessory_w >= r.trace.wheel_w[prop])
        assert r.internal_j > r.terminal_j  # I²R or battery efficiency loss


def test_battery_current_by_hand():
    """Leaf pack R = 0.01093·364.8²/24000 = 0.06061 Ω (Eq. 2-14, κ fitted by
    docs/calibrate_leaf.py); I = (V − √(V² − 4RP))/2R."""
    v = np.array([20.0])
    from app.energy.powertrain import run_powertrain

    tr = run_powertrain(v, np.array([2000.0]), LEAF)
    p = tr.terminal_w[0]
    r, volt = 0.01093 * 364.8**2 / 24000, 364.8
    i = (volt - np.sqrt(volt**2 - 4 * r * p)) / (2 * r)
    assert tr.internal_w[0] == pytest.approx(volt * i)
    assert LEAF.battery.resistance_ohm == pytest.approx(0.06061, abs=1e-5)


def test_regeneration_share_by_hand():
    """Leaf braking at 20 m/s with −2000 N at the wheels (−40 kW, below every regeneration
    limit): motor speed ω = 7.9377·20/0.3159 = 502.5 rad/s, drive loss 0.012·280·ω = 1688 W,
    motor-side demand −38 312 W; the motor takes regen_fraction of it (docs/calibrate_leaf.py
    fits it; the thesis's regeneration limits are torque, power and minimum speed only, §2.4)
    and the friction brakes the rest. Without ``regen.fraction`` in a file the motor takes all."""
    import copy

    from app.energy import vehicle_from_dict
    from app.energy.powertrain import run_powertrain

    v, f = np.array([20.0]), np.array([-2000.0])
    w_m = 7.9377 * 20.0 / 0.3159
    demand = -40000.0 + 0.012 * 280.0 * w_m
    assert demand == pytest.approx(-38312.0, abs=1.0)
    tr = run_powertrain(v, f, LEAF)
    share = LEAF.regen_fraction
    assert 0.85 <= share < 1.0
    assert tr.motor_mech_w[0] == pytest.approx(share * demand, rel=1e-9)
    assert tr.friction_brake_w[0] == pytest.approx((1 - share) * demand, rel=1e-9)
    data = copy.deepcopy(LEAF.parameters)
    del data["regen"]["fraction"]
    full = run_powertrain(v, f, vehicle_from_dict("leaf-2013", data))
    assert full.motor_mech_w[0] == pytest.approx(demand, rel=1e-9)
    assert full.friction_brake_w[0] == 0.0
    data["regen"]["fraction"] = {"value": 1.2, "unit": "1", "source": "test"}
    with pytest.raises(ValueError, match=r"regen\.fraction"):
        vehicle_from_dict("leaf-2013", data)


def test_trace_beyond_motor_power_is_flagged_not_clipped():
    """0→100 km/h in 4 s needs ~1636 kg·6.9 m/s²·27.8 m/s ≈ 315 kW; the Leaf has 80 kW."""
    t = np.arange(0.0, 10.0, 0.1)
    v = np.minimum(t * 6.94, 27.8)
    r = evaluate(SpeedProfile.from_speed_trace(t, v), LEAF)
    assert not r.feasible
    assert "motor" in r.message
    assert r.tractive.propel_j > 0.5 * LEAF.glider.inertial_mass_kg * 27.8**2 * 0.99


# Thesis §2.7 (p. 42, "The efficiency plots broken down by mode components in Appendix A"):
# acceleration 84.0–90.1 %, deceleration 71.4–84.3 % over the 24-mode matrix
# (1.5/2.5/3.5 m/s² × 40–110 km/h, 5 s cruise), cruise 31.3 % at 10 km/h and 85.7 % at 120 km/h.
# Read on the internal-battery basis (wheel vs battery internal energy, Eq. 2-18), the basis
# app/energy/analysis.py documents as THESIS_BASIS.
THESIS_EFFICIENCY = {
    "accel_min": 0.840,
    "accel_max": 0.901,
    "decel_min": 0.714,
    "decel_max": 0.843,
    "cruise_10kph": 0.313,
    "cruise_120kph": 0.857,
}


def leaf_efficiencies(vehicle=LEAF, basis=THESIS_BASIS) -> dict:
    mm = mode_matrix(vehicle, basis=basis)  # all 24 modes, also those beyond the motor envelope
    acc = [e.accel for e in mm]
    dec = [e.decel for e in mm]
    cr = cruise_efficiency(vehicle, np.array([10.0, 120.0]) / 3.6, basis=basis)
    return dict(
        zip(
            THESIS_EFFICIENCY,
            [min(acc), max(acc), min(dec), max(dec), cr[0], cr[1]],
            strict=True,
        )
    )


# Largest |model − thesis| in points the calibration reaches on the internal basis
# (docs/calibrate_leaf.txt §2: −0.02, +0.09, −0.00, −0.00, +0.02, −0.17), rounded up to the next
# 0.1 point (the regeneration share regen.fraction closes the deceleration maximum, docs/energy.md).
CALIBRATION_TOLERANCE_PT = {
    "accel_min": 0.1,
    "accel_max": 0.1,
    "decel_min": 0.1,
    "decel_max": 0.1,
    "cruise_10kph": 0.1,
    "cruise_120kph": 0.2,
}


@pytest.mark.parametrize("key", list(THESIS_EFFICIENCY))
def test_leaf_efficiencies_against_thesis(key):
    """Each of the thesis's six efficiency numbers within the calibration's reach."""
    got = leaf_efficiencies()[key]
    assert abs(got - THESIS_EFFICIENCY[key]) * 100 <= CALIBRATION_TOLERANCE_PT[key], got


def test_leaf_efficiencies_all_within_half_a_point():
    """The issue's aim: every one of the six thesis numbers (§2.7: 84.0–90.1, 71.4–84.3, 31.3 /
    85.7 %) within 0.5 point (reached with regen.fraction: worst 0.17, calibrate_leaf.txt §2)."""
    eff = leaf_efficiencies()
    worst = max(abs(eff[k] - t) * 100 for k, t in THESIS_EFFICIENCY.items())
    assert worst <= 0.5


def test_battery_resistance_enters_the_internal_basis_only():
    """κ (thesis Eq. 2-14) is identifiable from the six numbers only on the internal basis: on
    the terminal basis (wheels vs terminals, Fig. 2.13 read literally) it changes none of them,
    on the internal one (Eq. 2-18, I²R loss included) a stiffer pack lowers every efficiency."""
    import copy

    from app.energy import vehicle_from_dict

    data = copy.deepcopy(LEAF.parameters)
    data["battery"]["resistance_kappa_h"]["value"] *= 3
    stiff = vehicle_from_dict("leaf-2013", data)
    assert stiff.battery.resistance_ohm == pytest.approx(3 * LEAF.battery.resistance_ohm)
    base_t = leaf_efficiencies(basis="terminal")
    for key, value in leaf_efficiencies(stiff, basis="terminal").items():
        assert value == pytest.approx(base_t[key], abs=1e-9), key
    base_i = leaf_efficiencies()
    for key, value in leaf_efficiencies(stiff).items():
        if key != "cruise_10kph":  # 10 km/h draws ~1 kW: its I²R loss is tiny either way
            assert value < base_i[key] - 0.005, key
    prof = synthesize_mode(800.0, 100 / 3.6, DriverModel(2.5), dt_s=0.1)
    base, hi = evaluate(prof, LEAF), evaluate(prof, stiff)
    assert hi.terminal_j == pytest.approx(base.terminal_j, rel=1e-12)
    assert hi.internal_j > base.internal_j * 1.005  # while the battery's own loss does grow


def test_internal_basis_by_hand():
    """Internal-basis efficiency = wheel / (V·I − the accessory's own V·I), I from Eq. 2-17."""
    bat = LEAF.battery
    r, volt = bat.resistance_ohm, bat.voltage_v

    def internal_w(p):
        return volt * (volt - np.sqrt(volt * volt - 4 * r * p)) / (2 * r)

    assert accessory_battery_w(LEAF, "internal") == pytest.approx(internal_w(LEAF.accessory_w))
    assert accessory_battery_w(LEAF, "terminal") == LEAF.accessory_w
    prof = synthesize_mode(600.0, 70 / 3.6, DriverModel(2.5), dt_s=0.1)
    res = evaluate(prof, LEAF)
    acc_t, dec_t = state_efficiencies(res, LEAF, basis="terminal")
    acc_i, dec_i = state_efficiencies(res, LEAF, basis="internal")
    st = res.steps.a_mps2 > LEAF.predictive.accel_deadband_mps2
    wheel = res.trace.wheel_w[st] @ res.steps.dt_s[st]
    dt = res.steps.dt_s[st]
    batt = (internal_w(res.trace.terminal_w[st]) - internal_w(LEAF.accessory_w)) @ dt
    assert acc_i == pytest.approx(wheel / batt, rel=1e-9)
    # the battery loss sits on the propulsion side's input and the regeneration side's output
    assert acc_i < acc_t and dec_i < dec_t
    with pytest.raises(ValueError):
        accessory_battery_w(LEAF, "wheel")


def test_leaf_file_matches_calibration_output():
    """The Leaf's fitted constants are those docs/calibrate_leaf.py printed (calibrate_leaf.txt)."""
    from pathlib import Path

    import yaml

    txt = (Path(__file__).parents[2] / "docs" / "calibrate_leaf.txt").read_text(encoding="utf-8")
    out = yaml.safe_load(txt.split("## YAML values", 1)[1])
    d = LEAF.parameters
    los = d["motor"]["losses"]
    pairs = {
        "rolling_c0": d["glider"]["rolling_c0"],
        "drag_coef": d["glider"]["drag_coef"],
        "fd_fraction": d["final_drive"]["loss"]["fraction"],
        "kc": los["kc"],
        "ki": los["ki"],
        "kw": los["kw"],
        "const": los["const"],
        "regen_max_power_w": d["regen"]["max_power_w"],
        "regen_min_speed_mps": d["regen"]["min_speed_mps"],
        "regen_fraction": d["regen"]["fraction"],
        "max_charge_w": d["battery"]["max_charge_w"],
        "kappa_h": d["battery"]["resistance_kappa_h"],
        "eta_cruise_intercept_fit": d["predictive"]["eta_cruise_intercept"],
        "eta_cruise_slope_per_mps_fit": d["predictive"]["eta_cruise_slope_per_mps"],
    }
    for key, node in pairs.items():
        assert node["value"] == pytest.approx(out[key], rel=1e-9), key


def test_thesis_form_overcharges_steep_slow_climbs():
    """docs/predictive_grade.txt: the thesis's η_cruise(v) is fitted on level road, so on a
    steep slow climb its predictive model charges far more than the full model, whose
    efficiency there is above 80 %."""
    from app.energy import run_powertrain
    from app.energy.tractive import tractive_forces

    v = np.array([20 / 3.6])
    g = np.array([0.08])
    f = tractive_forces(v, np.zeros(1), g, LEAF.glider).total_n
    full = run_powertrain(v, f, LEAF).terminal_w[0] - LEAF.accessory_w
    pred = predictive_power_w(v, 0.0, g, LEAF_THESIS)[0]
    assert f[0] * v[0] / full > 0.8
    assert pred / full > 1.5


@pytest.mark.parametrize("name", ["leaf-2013", "zoe-2022", "bolt-2017"])
def test_loss_form_holds_on_grades(name):
    """docs/fit_predictive.txt §1: the loss form (each file's fit) is within 3.5 % of the
    full model's traction power on steady climbs of 2–8 % at 20, 50 and 90 km/h (worst: the
    Leaf, +3.2 % at 2 %, 20 km/h; the thesis form is ×1.3–1.8 there, predictive_grade.txt)
    and within 8 % on descents of 4–8 % (worst −7.3 %; the thesis form's −37 %)."""
    from app.energy import run_powertrain
    from app.energy.tractive import tractive_forces

    veh = load_vehicle(name)
    assert veh.predictive.form == "loss"
    v, g = np.meshgrid(np.array([20.0, 50.0, 90.0]) / 3.6, [0.02, 0.04, 0.06, 0.08, -0.04, -0.08])
    v, g = v.ravel(), g.ravel()
    f = tractive_forces(v, np.zeros_like(v), g, veh.glider).total_n
    full = run_powertrain(v, f, veh).terminal_w - veh.accessory_w
    ratio = predictive_power_w(v, 0.0, g, veh) / full
    assert np.all(np.abs(ratio[g > 0] - 1) < 0.035), ratio[g > 0]
    assert np.all(np.abs(ratio[g < 0] - 1) < 0.08), ratio[g < 0]


def test_loss_form_by_hand():
    """Leaf loss form (file coefficients): P/η_p + l0 + l1·v + k·F² while propelling,
    η_r·max(P, −cap) + the same losses of the capped force while braking, nothing at rest.
    At 20 m/s, F = +2000 N: 40 000/1.0 + 795.58 + 84.247·20 + 1.5528e-4·2000² = 43 101.6 W;
    F = −2000 N: −40 000·0.98491 + 3101.6 = −36 294.8 W; F = −5000 N (−100 kW, beyond the
    63.51 kW cap; F_c = −3175.5 N): −63 510·0.98491 + 795.6 + 1684.9 + 1565.8 = −58 505.3 W."""
    from app.energy import predictive_traction_w

    c = LEAF.predictive
    v = np.array([20.0, 20.0, 20.0, 0.0])
    p = np.array([40e3, -40e3, -100e3, 0.0])
    got = predictive_traction_w(p, v, np.zeros(4), c)
    assert got == pytest.approx([43101.6, -36294.8, -58505.3, 0.0], abs=0.2)
    from app.energy.predictive import loss_form_terms

    x = np.column_stack(loss_form_terms(p, v, c.regen_max_power_w))
    coef = [1 / c.eta_propel, c.eta_regen, c.loss_const_w, c.loss_speed_w_s_per_m,
            c.loss_force_w_per_n2]  # fmt: skip
    assert x @ coef == pytest.approx(got, rel=1e-12)  # the fits' terms are the same model


def test_thesis_form_coefficient_by_state():
    """Eq. 2-22: accelerating P/0.86, decelerating P·0.74 (thesis Leaf values)."""
    v = np.array([10.0, 10.0])
    a = np.array([1.0, -1.0])
    p = tractive_power_w(v, a, 0.0, LEAF.glider)
    pred = predictive_power_w(v, a, 0.0, LEAF_THESIS)
    assert pred[0] == pytest.approx(p[0] / 0.86)
    assert pred[1] == pytest.approx(p[1] * 0.74)
    # the same through the coefficient override, and the form's name keeps caches apart
    assert predictive_power_w(v, a, 0.0, LEAF, coeffs=LEAF.predictive.as_form("thesis")) == (
        pytest.approx(pred)
    )
    assert LEAF_THESIS.name == "leaf-2013:thesis"
    assert with_predictive_form(LEAF_THESIS, "loss") == LEAF


def test_predictive_vectorized_over_edges():
    """A (3, 1000) grid of edges in one call gives the same as one edge at a time."""
    rng = np.random.default_rng(1)
    v = rng.uniform(5, 35, (3, 1000))
    g = rng.uniform(-0.08, 0.08, (3, 1000))
    for veh in (LEAF, LEAF_THESIS):
        out = predictive_power_w(v, 0.0, g, veh)
        assert out.shape == (3, 1000)
        assert out[2, 7] == pytest.approx(float(predictive_power_w(v[2, 7], 0.0, g[2, 7], veh)))


@pytest.mark.parametrize("name", ["leaf-2013", "zoe-2022", "bolt-2017"])
def test_predictive_never_below_tractive(name):
    """docs/model.md §5's no-negative-cycle argument, per sample: in both forms the predicted
    traction power is at least the wheel power (propulsion charged at ≥ 1×, regeneration
    credited at ≤ 1×, losses ≥ 0), over random speeds 0–40 m/s, accelerations ±4 m/s² and
    grades ±20 %, so a closed loop (net wheel energy = its road load > 0) is never negative."""
    rng = np.random.default_rng(5)
    v = np.concatenate(([0.0], rng.uniform(0, 40, 20000)))
    a = np.concatenate(([0.0], rng.uniform(-4, 4, 20000)))
    g = np.concatenate(([0.0], rng.uniform(-0.2, 0.2, 20000)))
    veh = load_vehicle(name)
    p = tractive_power_w(v, a, g, veh.glider)
    for form in ("loss", "thesis"):
        pred = predictive_power_w(v, a, g, with_predictive_form(veh, form))
        assert np.all(pred >= p - 1e-9), form


@pytest.mark.parametrize("form", ["loss", "thesis"])
def test_no_negative_predictive_energy_on_closed_loops(form):
    """Loops from rest to rest that end where they began (climb, then descend the same
    height, at random speeds, grades and aggressiveness): predictive > net tractive > 0."""
    rng = np.random.default_rng(3)
    for _ in range(8):
        length, grade = rng.uniform(200, 1500), rng.uniform(0.01, 0.15)
        up, down = rng.uniform(20, 90, 2) / 3.6
        drv = DriverModel(rng.uniform(1.0, 3.5))
        segs = [Segment(length, up, grade=grade), Segment(length, down, grade=-grade,
                                                           stop_at_end=True)]  # fmt: skip
        for name in ("leaf-2013", "zoe-2022", "bolt-2017"):
            veh = with_predictive_form(load_vehicle(name), form)
            r = evaluate(synthesize_route(segs, drv), veh)
            assert r.predictive_j > r.tractive.net_j > 0, (name, length, grade)


def test_predictive_bounds_are_checked():
    """A vehicle file whose coefficients would allow a negative loop is refused, naming the
    field: efficiencies above 1, negative losses, a form without its coefficients."""
    import copy

    from app.energy import vehicle_from_dict

    for key, value, pattern in (
        ("eta_regen", 1.05, r"predictive\.eta_regen"),
        ("eta_propel", 0.0, r"predictive\.eta_propel"),
        ("loss_const_w", -1.0, r"predictive\.loss_const_w"),
        ("eta_decel", 1.2, r"predictive\.eta_decel"),
    ):
        data = copy.deepcopy(LEAF.parameters)
        data["predictive"][key]["value"] = value
        with pytest.raises(ValueError, match=pattern):
            vehicle_from_dict("leaf-2013", data)
    data = copy.deepcopy(LEAF.parameters)
    del data["predictive"]["loss_force_w_per_n2"]
    with pytest.raises(ValueError, match=r"needs predictive\.loss_force_w_per_n2"):
        vehicle_from_dict("leaf-2013", data)
    data["predictive"]["form"] = "thesis"  # the thesis form does not need it
    assert vehicle_from_dict("leaf-2013", data).predictive.form == "thesis"
    data["predictive"]["form"] = "ratio"
    with pytest.raises(ValueError, match=r"predictive\.form"):
        vehicle_from_dict("leaf-2013", data)


@pytest.mark.parametrize("name", ["leaf-2013", "zoe-2022", "bolt-2017"])
def test_loss_coefficients_are_the_fit_output(name):
    """Each file's loss-form coefficients are what app.energy.fit.fit_loss_form returns for
    its full model (docs/fit_predictive.txt §1, rounded there to 4–5 digits)."""
    from app.energy.fit import fit_loss_form

    veh = load_vehicle(name)
    fit = fit_loss_form(veh)
    for key in (*veh.predictive.coefficients("loss"), "regen_max_power_w"):
        assert getattr(veh.predictive, key) == pytest.approx(getattr(fit, key), rel=1e-4,
                                                             abs=1e-9), key  # fmt: skip


def test_fit_from_measurements_recovers_a_known_model():
    """The public-data fit is exact on figures a loss-form model produced: the Leaf's loss
    form's own energies on UDDS, HWFET, 505 and four steady states (two on a 6 % grade)
    give back its five coefficients."""
    from app.energy.fit import (
        Measurement,
        fit_loss_form_to_measurements,
        steady_measurement,
    )

    ms = [Measurement(load_cycle(c), evaluate(load_cycle(c), LEAF).predictive_j, c)
          for c in ("udds", "hwfet", "udds505")]  # fmt: skip
    for kph, grade in ((30, 0.0), (90, 0.0), (30, 0.06), (70, 0.06)):
        v = np.array([kph / 3.6])
        power_w = float(predictive_power_w(v, 0.0, grade, LEAF)[0])
        ms.append(steady_measurement(v[0], grade, power_w))
    got = fit_loss_form_to_measurements(
        LEAF, ms, regen_max_power_w=LEAF.predictive.regen_max_power_w
    )
    for key in LEAF.predictive.coefficients("loss"):
        assert getattr(got, key) == pytest.approx(getattr(LEAF.predictive, key), rel=1e-4), key
    with pytest.raises(ValueError, match="cannot fit"):
        fit_loss_form_to_measurements(LEAF, ms[:2])


def test_505_synthesis_net_wheel_energy_thesis():
    """Thesis §1.6: the synthesized 505's net wheel energy is within 3.4 % of the cycle's.

    With the hill durations taken as moving time (first to last non-zero sample) we get −3.35 %;
    rest-to-rest durations (the "direct reconstruction" of docs/model.md §1) give −5.6 %.
    """
    cyc = evaluate(load_cycle("udds505"), LEAF).tractive.net_j
    syn = evaluate(synthesize_505()[0], LEAF).tractive.net_j
    assert 100 * (syn / cyc - 1) == pytest.approx(-3.4, abs=0.2)
    direct = evaluate(synthesize_505(moving_time=False)[0], LEAF).tractive.net_j
    assert 100 * (direct / cyc - 1) == pytest.approx(-5.6, abs=0.3)


def test_zoe_terminal_energy_close_to_fastsim():
    """FASTSim 3.1's own Zoe on HWFET: 8097.7 kJ at the terminals (bench_energy_fastsim.py).

    Our full model with the same parameters lands within 2 % on HWFET and 4 % on UDDS (4885.6 kJ).
    """
    zoe = load_vehicle("zoe-2022")
    assert evaluate(load_cycle("hwfet"), zoe).terminal_j / 1e3 == pytest.approx(8097.7, rel=0.02)
    assert evaluate(load_cycle("udds"), zoe).terminal_j / 1e3 == pytest.approx(4885.6, rel=0.04)


@pytest.mark.parametrize("name", ["leaf-2013", "zoe-2022", "bolt-2017"])
def test_compiled_power_is_the_numpy_model(name):
    """The compiled twin the router's transition loop calls (predictive.power_one_w, and
    tractive.tractive_force_one_n under it) gives the numpy model's power plus the
    accessory load bit for bit, in both forms, over random speeds 0–40 m/s (and rest),
    accelerations ±4 m/s² (and 0, the cruise; the thesis form's dead band edges) and
    grades ±20 %: it is the same arithmetic in the same order, not a refit."""
    from app.energy import PredictivePower
    from app.energy.predictive import power_one_w
    from app.synthesis._jit import numba

    @numba.njit
    def compiled(v, a, g, par):
        out = np.empty(v.size)
        for i in range(v.size):
            out[i] = power_one_w(v[i], a[i], g[i], par)
        return out

    rng = np.random.default_rng(11)
    v = np.concatenate(([0.0, 0.0, 10.0, 10.0], rng.uniform(0, 40, 20000)))
    a = np.concatenate(([0.0, -1.0, 0.05, -0.05], rng.uniform(-4, 4, 20000)))
    a[100:2000] = 0.0
    g = np.concatenate(([0.0, 0.1, 0.0, -0.05], rng.uniform(-0.2, 0.2, 20000)))
    for form in ("loss", "thesis"):
        power = PredictivePower(with_predictive_form(load_vehicle(name), form))
        expected = predictive_power_w(v, a, g, power.vehicle) + power.vehicle.accessory_w
        assert np.array_equal(power(v, a, g), expected)
        assert np.array_equal(compiled(v, a, g, power.params), expected), form
