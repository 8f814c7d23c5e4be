"""Legal speed defaults: how well the urban/rural call and the country rules match OSM.

``python -m benchmarks speed_rules`` builds each region's graph (Andorra, Monaco,
Helsinki, Moscow, and Krems, which the rules were never tuned on) and prints:

1. **Sources**: edges whose limit comes from a tag, a country rule (urban, rural,
   road class) or a fallback (``edge_speed_source``).
2. **Urban/rural call** against the ways whose tags state the context
   (``source:maxspeed=AT:urban`` ...) and, for city extracts (Monaco, Helsinki,
   Moscow: every road lies in the built-up area), the share called urban. The call
   here ignores those tags (evidence of :mod:`app.graph.urban` only).
3. **Tagged limits predicted**: every edge with a numeric ``maxspeed`` is treated as
   untagged; the share where the country rule gives the signed limit exactly, and the
   mean absolute error of the rule and of the old imputation (the region's mean of the
   other tagged edges of the same highway type, as osmnx ``add_edge_speeds`` imputes;
   "exact" for it = within 2.5 km/h).
"""

from __future__ import annotations

import numpy as np

import app.graph.build as B
from app.graph import region_from_files
from app.graph.regions import builtin_regions, default_data_dir
from app.graph.speed import (
    SPEED_SOURCE_NAMES,
    SPEED_TAG,
    legal_default_kph,
    parse_maxspeed_kph,
    speed_context,
)
from app.graph.urban import CONTEXT_KEYS, built_up_share, read_built_up, tagged_context

CITY_EXTRACTS = ("monaco", "helsinki", "moscow")


def _specs() -> dict:
    osm = default_data_dir() / "osm"
    return {
        **builtin_regions(),
        "moscow": region_from_files("moscow", [osm / "moscow.osm.gz"], [], "RU"),
        "krems": region_from_files("krems", [osm / "krems.osm.gz"], [], "AT"),
    }


def study(spec) -> dict:
    edges = B.build_edges(spec)
    sources = np.bincount(edges.speed_source, minlength=len(SPEED_SOURCE_NAMES))
    data = B.read_drivable(spec.osm_files)
    built = read_built_up(spec.osm_files)
    lat0 = float(np.mean(edges.node_lat[edges.end_nodes()]))
    share = built_up_share(built, [edges.lonlat(e) for e in range(len(edges))], lat0)
    rows = []
    for e, sh in enumerate(share):
        tags = data.ways[int(edges.osmid[e])][1]
        hw = str(edges.highway[e])
        bare = {k: v for k, v in tags.items() if k not in CONTEXT_KEYS}
        context, _ = speed_context(bare, hw, float(sh), spec.country)
        signed = parse_maxspeed_kph(tags.get("maxspeed"), spec.country)
        numeric = signed is not None and str(tags.get("maxspeed", "")).strip()[:1].isdigit()
        rows.append(
            {
                "hw": hw,
                "len": float(edges.length_m[e]),
                "truth": tagged_context(tags),
                "call": "urban" if context.startswith(("urban", "living")) else "rural",
                "rule": legal_default_kph(spec.country, context),
                "signed": signed if numeric else None,
                "old": float(edges.speed_kph[e]) if edges.speed_source[e] == SPEED_TAG else None,
            }
        )
    return {"sources": sources, "rows": rows}


def _old_mean_loo(rows: list[dict]) -> np.ndarray:
    """Per signed edge, the mean of the *other* signed edges of its highway type (the old
    imputation, left one out so it is not fitted on the edge it predicts); NaN if alone."""
    sums: dict[str, float] = {}
    counts: dict[str, int] = {}
    for r in rows:
        sums[r["hw"]] = sums.get(r["hw"], 0.0) + r["signed"]
        counts[r["hw"]] = counts.get(r["hw"], 0) + 1
    return np.array(
        [(sums[r["hw"]] - r["signed"]) / (counts[r["hw"]] - 1) if counts[r["hw"]] > 1
         else np.nan for r in rows]
    )  # fmt: skip


def main() -> None:
    specs = _specs()
    print(f"{'region':9} " + " ".join(f"{n:>15}" for n in SPEED_SOURCE_NAMES))
    results = {}
    for name in ("andorra", "monaco", "helsinki", "moscow", "krems"):
        results[name] = res = study(specs[name])
        print(f"{name:9} " + " ".join(f"{int(c):15d}" for c in res["sources"]), flush=True)
    print("\nurban/rural call (evidence only) against context tags / city extracts")
    for name, res in results.items():
        rows = res["rows"]
        lab = [r for r in rows if r["truth"] is not None]
        line = f"{name:9} labelled {len(lab):4d}"
        if lab:
            ok = np.array([r["call"] == r["truth"] for r in lab])
            w = np.array([r["len"] for r in lab])
            urb = np.array([r["truth"] == "urban" for r in lab])
            line += (f"  right {ok.mean():.2f} (by length {w[ok].sum() / w.sum():.2f}),"
                     f" urban {ok[urb].mean() if urb.any() else np.nan:.2f},"
                     f" rural {ok[~urb].mean() if (~urb).any() else np.nan:.2f}")  # fmt: skip
        if name in CITY_EXTRACTS:
            w = np.array([r["len"] for r in rows])
            urb = np.array([r["call"] == "urban" for r in rows])
            by_len = w[urb].sum() / w.sum()
            line += f"  city extract: called urban {urb.mean():.2f} (by length {by_len:.2f})"
        print(line)
    print("\nsigned limits predicted by the country rule / by the old regional mean")
    for name, res in results.items():
        rows = [r for r in res["rows"] if r["signed"] is not None]
        if not rows:
            print(f"{name:9} no numeric maxspeed")
            continue
        signed = np.array([r["signed"] for r in rows])
        rule = np.array([r["rule"] for r in rows])
        old = _old_mean_loo(rows)
        print(f"{name:9} {len(rows):4d} edges: rule exact {np.mean(np.isclose(rule, signed)):.2f}, "
              f"MAE rule {np.mean(np.abs(rule - signed)):5.1f} km/h; regional mean (left one "
              f"out) exact {np.nanmean(np.abs(old - signed) < 2.5):.2f}, "
              f"MAE {np.nanmean(np.abs(old - signed)):5.1f} km/h")  # fmt: skip


if __name__ == "__main__":
    main()
