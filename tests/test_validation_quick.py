"""The validation command's quick run (``python -m benchmarks validation --quick``).

Runs the real command in-process (6 seeded pairs per region, every vehicle, FASTSim 3.1's
Zoe) on the session's freshly built regions, and holds its figures to bounds that follow
from physics or from measurements recorded elsewhere; the full run and its figures are
docs/validation.md.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from benchmarks import bench_validation as B
from benchmarks import fastsim_drive as F


@pytest.fixture(scope="module")
def quick(andorra, monaco, helsinki, graph_cache, tmp_path_factory):
    """The quick run's results and output folder (regions from the session's cache)."""
    out = tmp_path_factory.mktemp("validation")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ECOROUTE_CACHE_DIR", str(graph_cache))
        results = B.main(["--quick", f"--out={out}"])
    return results, out


pytestmark = pytest.mark.slow


def test_quick_run_writes_the_page_its_plots_and_figures(quick):
    results, out = quick
    text = (out / "validation.md").read_text()
    for heading in ("## Summary", "## 1. FASTSim", "## 2. Predictive", "## 3. Red and green"):
        assert heading in text
    for name in ("validation_fastsim.png", "validation_predictive.png", "validation_redgreen.png"):
        assert name in results["plots"]
        assert (out / name).stat().st_size > 10_000
    figures = json.loads((out / "validation.json").read_text())["figures"]
    assert figures == pytest.approx(B.headline(results), nan_ok=True)
    # Every region got its seeded pairs, each with at least one candidate.
    for name in B.REGIONS:
        assert results["fastsim"][name]["pairs"] == B.QUICK_PAIRS
        assert results["fastsim"][name]["candidates"] >= B.QUICK_PAIRS


def test_fastsim_pitfalls_are_handled_on_made_up_traces(quick):
    """Each pitfall's check (benchmarks/fastsim_drive.py): FASTSim charges the road's climb
    within 1 cm when the grade is given by distance (the grade at the instants is off);
    from its maximum SOC (0.98) it refuses a 50 km/h −5 % descent that it regenerates from
    0.5; after a trace miss its grade is the first step's (0.01), not the road's; and with
    its efficiency table mirrored to regeneration it matches our full model within 1 %;
    braking 90 km/h to rest at 4 m/s² (~125 kW, beyond its 100 kW motor) it refuses."""
    pit = quick[0]["pitfalls"]
    assert pit["grade"]["ok"], pit["grade"]
    assert pit["soc"]["ok"], pit["soc"]
    assert pit["soc"]["run_once_kwh"] < 0
    assert pit["trace_miss"]["ok"], pit["trace_miss"]
    assert pit["trace_miss"]["grade_after_miss"] == [0.01]
    assert pit["regen_table"]["ok"], pit["regen_table"]
    assert pit["hard_brake"]["ok"], pit["hard_brake"]


def test_fastsim_pitfalls_are_handled_on_the_routes(quick):
    """On every real profile FASTSim follows, the climb it charges is the route's (to
    5 cm: the resampling maps distance exactly); no run gets near FASTSim's charge ramp
    below its maximum SOC (0.98), and a run it refuses is refused only for the pitfall
    checked above: braking harder than its 100 kW motor can regenerate (3 of the quick
    run's Andorra runs on the 2013 extract since issue 12 gave untagged roads their legal
    limits, 60 and 90 km/h outside towns, where the regional mean was lower)."""
    f = quick[0]["fastsim"]["all"]
    assert f["climb_err_max_m"] < 0.05
    assert f["soc_max"] < F.max_soc() - 0.2
    kinds = dict(f["fs_error_kinds"])
    assert f["fs_errors"] == sum(n for m, n in kinds.items() if "exceeds current max charge" in m)


def test_full_model_agrees_with_fastsim_where_the_physics_is_the_same(quick):
    """With FASTSim's efficiency table mirrored to regeneration, our zoe-2022 full model
    has FASTSim's own parameters (docs/energy.md: within 2 % on HWFET and at steady speed,
    2.8 % on UDDS); on real routes the median error must stay within 3 %, the p90 of |error|
    within 6 %. On level Helsinki the shipped FASTSim (whose only difference, the
    regeneration efficiency, matters little there) is within 3 % too."""
    fs = quick[0]["fastsim"]
    assert abs(fs["all"]["err_mfull"][0]) <= 3.0
    assert fs["all"]["err_mfull_p90abs"][0] <= 6.0
    assert abs(fs["helsinki"]["err_full"][0]) <= 3.0


def test_fastsim_follows_every_level_city_profile(quick):
    """Helsinki is level (no DEM) with city speed limits: 2.5 m/s² at 50 km/h takes about
    1600 kg · 2.5 m/s² · 13.9 m/s ≈ 56 kW plus road load, below the Zoe's 92 kW at the
    wheels (FASTSim: 100 kW motor, 0.92 transmission), so FASTSim follows every profile;
    and there our eco pick is within 0.5 % of FASTSim's best on at least 4 of the 6 pairs."""
    h = quick[0]["fastsim"]["helsinki"]
    assert h["profiles_followed"][0] == 1.0
    assert h["pick"]["n"] == 0 or h["pick"]["within"][0] >= 4 / 6


def test_confidence_intervals_are_well_formed(quick):
    """Every (estimate, low, high) is ordered low ≤ high, and shares lie in [0, 1]."""
    results = quick[0]
    checked = 0

    def walk(x, key=""):
        nonlocal checked
        if isinstance(x, dict):
            for k, v in x.items():
                walk(v, str(k))
        elif isinstance(x, tuple) and len(x) == 3 and all(isinstance(v, float) for v in x):
            est, lo, hi = x
            if np.isfinite(est):
                checked += 1
                assert lo <= hi, (key, x)
                if key in ("agree", "within", "profiles_followed", "pairs_followed"):
                    assert 0.0 <= lo <= hi <= 1.0 and 0.0 <= est <= 1.0, (key, x)

    walk({k: v for k, v in results.items() if k in ("fastsim", "scenario")})
    walk({f"{v}-{n}": f for (v, n), f in results["predictive"].items()})
    assert checked > 50


def test_red_green_scenario_is_consistent(quick):
    """The eco route is the least energy and the fastest the least time in each signal case,
    so savings and penalties are never negative; and each route's expected energy is the
    p_red-weighted mean of its all-red and all-green energies, so the expected eco energy
    is at least the same mean of the red and the green eco energies."""
    rows = quick[0]["scenario_rows"]
    assert rows, "no pair had candidates within 10 % travel time"
    for r in rows:
        for case in B.CASES:
            saving, penalty = r[case]
            assert saving >= -1e-9 and penalty >= -1e-9
        p = B.OPTIONS.p_red
        bound = p * r["red_eco_energy"] + (1 - p) * r["green_eco_energy"]
        assert r["expected_eco_energy"] >= bound - 1e-9


def test_a_rewritten_validation_page_keeps_the_soc_section(tmp_path):
    from benchmarks.bench_soc_fastsim import BEGIN, END, keep_section, write_section

    page = tmp_path / "validation.md"
    page.write_text("# Validation\n\n## 3. Red and green\n\ntext\n\n## Regenerating\n\nhow\n")
    write_section("| a | b |\n|---|---|\n| 1 | 2 |\n", page)
    written = page.read_text()
    assert written.index(BEGIN) < written.index("| 1 | 2 |") < written.index(END)
    assert written.index(END) < written.index("## Regenerating")
    new = keep_section(page, "# Validation\n\n## 3. Red and green\n\nnew\n\n## Regenerating\n")
    assert "new" in new and "| 1 | 2 |" in new and new.index(END) < new.index("## Regenerating")
    write_section("| a | b |\n|---|---|\n| 3 | 4 |\n", page)  # replaced, not added
    assert page.read_text().count(BEGIN) == 1 and "| 3 | 4 |" in page.read_text()
