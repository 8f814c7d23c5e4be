"""The in-memory region graph the router searches: flat numpy arrays, memory-mappable."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.graph.build import STOP_NAMES, STRUCTURE_NAMES
from app.graph.stations import Station

# Array names and dtypes written to / read from the cache (docs/graph.md documents each).
ARRAY_DTYPES: dict[str, str] = {
    "node_osmid": "int64", "node_lon": "float64", "node_lat": "float64",
    "node_elev_m": "float64", "node_stop": "uint8", "node_out_ptr": "int64",
    "node_elev_source": "uint8", "edge_speed_source": "uint8",
    "edge_u": "int32", "edge_v": "int32", "edge_key": "int32", "edge_osmid": "int64",
    "edge_length_m": "float64", "edge_speed_kph": "float64", "edge_speed_tagged": "bool",
    "edge_grade": "float64", "edge_rise_m": "float64", "edge_fall_m": "float64",
    "edge_structure": "uint8", "edge_highway": "int16", "edge_end_stop": "uint8",
    "edge_crossings": "int32", "edge_oneway": "bool", "edge_roundabout": "bool",
    "edge_min_lon": "float64", "edge_max_lon": "float64",
    "edge_min_lat": "float64", "edge_max_lat": "float64",
    "gp_ptr": "int64", "gp_offset_m": "float64", "gp_grade": "float64",
    "geom_ptr": "int64", "geom_lon": "float64", "geom_lat": "float64",
    "turn_from_edge": "int32", "turn_to_edge": "int32", "turn_angle_deg": "float32",
    "turn_uturn": "bool", "edge_original": "int32",
    "edge_name": "int32", "edge_ref": "int32", "name_utf8": "uint8", "name_ptr": "int64",
}  # fmt: skip


@dataclass
class RegionGraph:
    """A built region. Every ``node_*`` / ``edge_*`` / ``gp_*`` / ``geom_*`` / ``turn_*``
    name in :data:`ARRAY_DTYPES` is an attribute (a numpy array, read-only when mapped).

    Attributes
    ----------
    name
        Region name.
    has_elevation
        False for regions without DEM (every grade 0, node_elev_m 0).
    elevation
        Coverage of the DEM (share of nodes with a measured or void-filled height).
    meta
        Build metadata: ``highway_names``, ``stop_names``, clipping counts, cache key.
    """

    name: str
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, item: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if item in arrays:
            return arrays[item]
        raise AttributeError(item)

    @property
    def has_elevation(self) -> bool:
        return bool(self.meta.get("has_elevation"))

    @property
    def stations(self) -> list[Station]:
        """The region's charging stations, each snapped to a node (app/graph/stations.py)."""
        cached = self.__dict__.get("_stations")
        if cached is None:
            cached = [Station.from_json(s) for s in self.meta.get("stations", [])]
            self.__dict__["_stations"] = cached
        return cached

    @property
    def highway_names(self) -> list[str]:
        return list(self.meta["highway_names"])

    stop_names = STOP_NAMES
    structure_names = STRUCTURE_NAMES

    def street_names(self, index) -> list[str]:
        """The strings of ``edge_name`` / ``edge_ref`` indices ``index`` ("" for none)."""
        raw, ptr = self.arrays["name_utf8"], self.arrays["name_ptr"]
        return [bytes(raw[ptr[i] : ptr[i + 1]]).decode() for i in np.asarray(index).tolist()]

    def edge_label(self, e: int) -> tuple[str, str]:
        """(street name, road number) of edge ``e`` ("" for none)."""
        name, ref = self.street_names([self.arrays["edge_name"][e], self.arrays["edge_ref"][e]])
        return name, ref

    @property
    def n_nodes(self) -> int:
        return len(self.arrays["node_osmid"])

    @property
    def n_edges(self) -> int:
        """Edges of the turn graph: the road edges and their restricted copies."""
        return len(self.arrays["edge_u"])

    @property
    def n_road_edges(self) -> int:
        """Road edges: ``0 .. n_road_edges - 1``; the restricted copies come after them
        (``edge_original`` maps each edge to its road edge; app/graph/restrictions.py)."""
        return int(self.meta.get("road_edges", self.n_edges))

    def copies_of(self, edges) -> tuple[np.ndarray, np.ndarray]:
        """The restricted copies of road ``edges``: (copy edge ids, position in ``edges``)."""
        e = np.asarray(edges, dtype=np.int64)
        orig = self.arrays["edge_original"][self.n_road_edges :]
        hit = np.flatnonzero(np.isin(orig, e))
        pos = np.searchsorted(np.sort(e), orig[hit])
        return self.n_road_edges + hit, np.argsort(e)[pos]

    @property
    def bbox(self) -> tuple[float, float, float, float]:
        """(min_lon, min_lat, max_lon, max_lat) of all edge geometry."""
        a = self.arrays
        return (
            float(a["geom_lon"].min()),
            float(a["geom_lat"].min()),
            float(a["geom_lon"].max()),
            float(a["geom_lat"].max()),
        )

    def summary(self) -> dict[str, Any]:
        """The ``GET /regions`` entry: counts, bbox, stops (graph nodes by type), grades."""
        a = self.arrays
        stops = np.bincount(a["node_stop"], minlength=len(STOP_NAMES))
        road = self.n_road_edges  # not the restricted copies
        g = np.abs(a["edge_grade"][:road])
        tagged = int(a["edge_speed_tagged"][:road].sum())
        restrictions = self.meta.get("turn_restrictions", {})
        return {
            "name": self.name,
            "nodes": self.n_nodes,
            "edges": road,
            "bbox": list(self.bbox),
            "has_elevation": self.has_elevation,
            "stops": {n: int(stops[i]) for i, n in enumerate(STOP_NAMES) if n != "none"},
            "grade": {
                "mean_abs": float(g.mean()) if g.size else 0.0,
                "p95_abs": float(np.percentile(g, 95)) if g.size else 0.0,
                "max_abs": float(g.max()) if g.size else 0.0,
            },
            "speed_limit_source": {"tagged": tagged, "imputed": road - tagged},
            "speed_source": self.speed_source_counts(),
            "elevation": self.elevation,
            "warnings": list(self.meta.get("warnings", [])),
            "turn_restrictions": {
                key: restrictions.get(key, 0 if key != "skipped" else {})
                for key in ("parsed", "applied", "skipped", "copies")
            },
            "charging_stations": {
                "stations": len(self.stations),
                "with_connectors": sum(1 for st in self.stations if st.sockets),
                "left_out": int(self.meta.get("stations_dropped", 0)),
            },
        }

    @property
    def elevation(self) -> dict[str, Any]:
        """Elevation coverage (``GET /regions``): nodes by height source, the share with a
        height (``coverage``), the DEM files (their names, not the server's paths), voids
        filled and left, the smoothing window."""
        out = dict(self.meta.get("elevation", {}))
        if "dem_files" in out:
            out["dem_files"] = [Path(f).name for f in out["dem_files"]]
        return out

    def speed_source_counts(self) -> dict[str, int]:
        """Road edges per speed-limit source (``edge_speed_source``: tag, country rule,
        fallback)."""
        names = self.meta.get("speed_source_names", [])
        src = self.arrays["edge_speed_source"][: self.n_road_edges]
        counts = np.bincount(src, minlength=len(names))
        return {n: int(counts[i]) for i, n in enumerate(names)}

    def lift_path(self, edges: list[int]) -> list[int]:
        """The turn-graph path that drives road ``edges`` in order: where a turn leads onto
        a restricted copy (app/graph/restrictions.py), the copy. From a turn the graph
        lacks (a restricted manoeuvre) on, the road edges are kept as given."""
        if self.n_edges == self.n_road_edges or not edges:
            return list(edges)
        a = self.arrays
        frm, to, orig = a["turn_from_edge"], a["turn_to_edge"], a["edge_original"]
        out = [int(edges[0])]
        for nxt in edges[1:]:
            lo, hi = np.searchsorted(frm, [out[-1], out[-1] + 1])
            cand = to[lo:hi][orig[to[lo:hi]] == nxt]
            out.append(int(cand[0]) if cand.size else int(nxt))
        return out

    def edges_in_bbox(self, bbox: tuple[float, float, float, float]) -> np.ndarray:
        """Indices of road edges whose geometry's bounding box meets ``bbox``."""
        w, s, e, n = bbox
        a = {k: v[: self.n_road_edges] for k, v in self.arrays.items() if k.startswith("edge_")}
        hit = (
            (a["edge_max_lon"] >= w)
            & (a["edge_min_lon"] <= e)
            & (a["edge_max_lat"] >= s)
            & (a["edge_min_lat"] <= n)
        )
        return np.flatnonzero(hit)

    def edge_coords(self, e: int) -> np.ndarray:
        """(k, 2) lon/lat vertices of edge ``e``."""
        a = self.arrays
        lo, hi = a["geom_ptr"][e], a["geom_ptr"][e + 1]
        return np.column_stack([a["geom_lon"][lo:hi], a["geom_lat"][lo:hi]])

    def to_networkx(self) -> Any:
        """An osmnx-style MultiDiGraph (node ids = OSM ids; x, y, elevation, NaN where the
        DEM has no height; edge length, speed_kph, speed_source, grade, geometry, ...),
        e.g. for osmnx routing or plotting."""
        import networkx as nx
        from shapely import LineString

        a = self.arrays
        G = nx.MultiDiGraph(crs="epsg:4326", name=self.name)
        ids = a["node_osmid"]
        for i in range(self.n_nodes):
            G.add_node(
                int(ids[i]),
                x=float(a["node_lon"][i]),
                y=float(a["node_lat"][i]),
                elevation=(
                    float(a["node_elev_m"][i]) if a["node_elev_source"][i] else float("nan")
                ),
                stop=STOP_NAMES[a["node_stop"][i]],
            )
        hw = self.highway_names
        speed_names = self.meta.get("speed_source_names", [])
        for e in range(self.n_road_edges):
            G.add_edge(
                int(ids[a["edge_u"][e]]),
                int(ids[a["edge_v"][e]]),
                key=int(a["edge_key"][e]),
                osmid=int(a["edge_osmid"][e]),
                length=float(a["edge_length_m"][e]),
                speed_kph=float(a["edge_speed_kph"][e]),
                speed_tagged=bool(a["edge_speed_tagged"][e]),
                speed_source=speed_names[a["edge_speed_source"][e]],
                grade=float(a["edge_grade"][e]),
                rise_m=float(a["edge_rise_m"][e]),
                fall_m=float(a["edge_fall_m"][e]),
                structure=STRUCTURE_NAMES[a["edge_structure"][e]],
                highway=hw[a["edge_highway"][e]],
                end_stop=STOP_NAMES[a["edge_end_stop"][e]],
                oneway=bool(a["edge_oneway"][e]),
                geometry=LineString(self.edge_coords(e)),
            )
        return G
