"""Topological city maps: the map file format, its validator, shortest paths
and a PNG drawing.

A map is data (``hierarchies/maps/*.yaml``, format in docs/maps.md): numbered
intersections with 2-D coordinates in metres, directed streets between them
and the pickup / drop-off stands of a taxi. :func:`load_map` reads a file,
checks all of it and raises one :class:`~hrlkit.errors.ConfigError` listing
every problem with its file, line and column, so a designer fixes a broken
map in one pass.

The loaded :class:`CityMap` answers the questions the taxi simulators and
learners ask: the successors of a node, an edge's length, the total
navigable length, all-pairs shortest paths (Floyd–Warshall in numpy; 61 nodes
take a few milliseconds) and a drawing with one-way arrows, stands and an
optional route.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import hrlkit
from hrlkit.errors import ConfigError, Diagnostic, Location, allowed, did_you_mean, type_name
from hrlkit.yamlio import load_marked, loads_marked, where

#: The map format this module reads (the file's ``format_version``).
FORMAT_VERSION = 1

#: Where the built-in maps live (``hierarchies/maps`` in the source tree).
MAPS_DIR = hrlkit.SHIPPED / "maps"

_TOP_KEYS = {
    "format_version": True,
    "name": True,
    "units": False,
    "description": False,
    "nodes": True,
    "streets": False,
    "edges": False,
    "stands": True,
}
_NODE_KEYS = {"id": True, "name": True, "x": True, "y": True}
_STREET_KEYS = {"name": True, "oneway": False, "nodes": True}
_EDGE_KEYS = {"from": True, "to": True, "length": False, "name": False}
_STAND_KEYS = {"node": True, "name": True}

#: How many node names an error message lists before it says "and N more".
_LIST_LIMIT = 8


# -- the loaded map ---------------------------------------------------------------
@dataclass(frozen=True)
class Node:
    """An intersection: its id (1..N), name and position in metres."""

    id: int
    name: str
    x: float
    y: float


@dataclass(frozen=True)
class Edge:
    """A directed street segment from ``source`` to ``target``."""

    source: int
    target: int
    length: float
    street: str | None = None


@dataclass(frozen=True)
class Street:
    """A street as the file lists it: consecutive intersections in order."""

    name: str
    oneway: bool
    nodes: tuple[int, ...]


@dataclass(frozen=True)
class Stand:
    """A pickup / drop-off stand; ``number`` is 1-based in file order."""

    number: int
    node: int
    name: str


@dataclass
class ShortestPaths:
    """All-pairs shortest paths under one edge weight.

    ``matrix[u - 1, v - 1]`` is the distance from node u to node v (inf when v
    cannot be reached); ``next_hop[u - 1, v - 1]`` the first node after u on a
    shortest path (0 when u == v or unreachable).
    """

    matrix: np.ndarray
    next_hop: np.ndarray

    def distance(self, u: int, v: int) -> float:
        return float(self.matrix[u - 1, v - 1])

    def path(self, u: int, v: int) -> list[int]:
        """The nodes of a shortest path from u to v, both included."""
        if not math.isfinite(self.matrix[u - 1, v - 1]):
            raise ValueError(f"node {v} cannot be reached from node {u}")
        route = [u]
        while route[-1] != v:
            route.append(int(self.next_hop[route[-1] - 1, v - 1]))
        return route


@dataclass
class CityMap:
    """A validated topological map. Build one with :func:`load_map`."""

    name: str
    nodes: dict[int, Node]
    edges: dict[tuple[int, int], Edge]
    stands: list[Stand]
    streets: list[Street] = field(default_factory=list)
    description: str = ""
    file: str = "<memory>"

    def __post_init__(self) -> None:
        self._succ: dict[int, list[int]] = {n: [] for n in self.nodes}
        self._pred: dict[int, list[int]] = {n: [] for n in self.nodes}
        for u, v in self.edges:
            self._succ[u].append(v)
            self._pred[v].append(u)
        for lists in (self._succ, self._pred):
            for n in lists:
                lists[n].sort()

    # -- facts ---------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_stands(self) -> int:
        return len(self.stands)

    @property
    def node_ids(self) -> list[int]:
        return sorted(self.nodes)

    @property
    def stand_nodes(self) -> list[int]:
        """Node id of each stand, in stand order (stand k is ``stand_nodes[k-1]``)."""
        return [s.node for s in self.stands]

    @property
    def coords(self) -> np.ndarray:
        """(N, 2) array of node coordinates in metres; row ``id - 1``."""
        return np.array([[self.nodes[i].x, self.nodes[i].y] for i in self.node_ids], dtype=float)

    def successors(self, node: int) -> list[int]:
        """Nodes one edge away from ``node`` (ascending ids)."""
        return list(self._succ[node])

    def predecessors(self, node: int) -> list[int]:
        return list(self._pred[node])

    def length(self, u: int, v: int) -> float:
        """Length in metres of the edge u -> v (KeyError if there is none)."""
        return self.edges[(u, v)].length

    def total_length(self) -> float:
        """Navigable length in metres, each direction of a two-way street counted."""
        return float(sum(e.length for e in self.edges.values()))

    def median_street_length(self) -> float:
        """The median length of a directed edge (m): the map's own scale, which length-like settings follow."""
        return float(np.median([e.length for e in self.edges.values()]))

    def n_oneway_edges(self) -> int:
        """Directed edges whose reverse is not an edge."""
        return sum(1 for (u, v) in self.edges if (v, u) not in self.edges)

    def facts(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "file": self.file,
            "nodes": self.n_nodes,
            "edges": len(self.edges),
            "oneway_edges": self.n_oneway_edges(),
            "stands": self.n_stands,
            "total_length_m": round(self.total_length(), 1),
        }

    # -- paths ---------------------------------------------------------------------
    def shortest_paths(self, weight: Callable[[Edge], float] | None = None) -> ShortestPaths:
        """All-pairs shortest paths (Floyd–Warshall); weight defaults to length."""
        n = self.n_nodes
        dist = np.full((n, n), np.inf)
        nxt = np.zeros((n, n), dtype=np.int64)
        np.fill_diagonal(dist, 0.0)
        for (u, v), edge in self.edges.items():
            w = float(edge.length if weight is None else weight(edge))
            if w < 0:
                raise ValueError(f"negative weight {w} on edge {u} -> {v}")
            if w < dist[u - 1, v - 1]:
                dist[u - 1, v - 1] = w
                nxt[u - 1, v - 1] = v
        for k in range(n):
            via = dist[:, k : k + 1] + dist[k : k + 1, :]
            better = via < dist
            dist = np.where(better, via, dist)
            nxt = np.where(better, nxt[:, k : k + 1], nxt)
        return ShortestPaths(dist, nxt)

    # -- drawing -------------------------------------------------------------------
    def draw(
        self, path_png: str | os.PathLike, route: Sequence[int] | None = None, title: str | None = None, dpi: int = 120
    ) -> Path:
        """Draw the map as a PNG: streets, one-way arrows, stands, and a route.

        ``route`` is a sequence of node ids (consecutive ones need not be
        adjacent; they are joined by straight lines). Returns the PNG's path.
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=self.figure_size())
        FigureCanvasAgg(fig)
        self.draw_on(fig.add_subplot(), route, title)
        path = Path(path_png)
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
        return path

    def figure_size(self) -> tuple[float, float]:
        """A figure size (inches) with the map's aspect ratio."""
        xs, ys = [n.x for n in self.nodes.values()], [n.y for n in self.nodes.values()]
        width, height = max(max(xs) - min(xs), 1.0), max(max(ys) - min(ys), 1.0)
        scale = 10.0 / max(width, height)
        return max(4.0, width * scale + 2), max(4.0, height * scale + 2)

    def draw_on(self, ax: Any, route: Sequence[int] | None = None, title: str | None = None) -> None:
        """Draw the map on a matplotlib Axes: streets, one-way arrows, names, stands, and a route."""
        from matplotlib.patches import FancyArrowPatch

        xy = {i: (n.x, n.y) for i, n in self.nodes.items()}
        xs = [p[0] for p in xy.values()]
        ys = [p[1] for p in xy.values()]
        span = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
        ax.set_aspect("equal")

        for u, v in self.edges:
            (x0, y0), (x1, y1) = xy[u], xy[v]
            if (v, u) in self.edges:
                if u < v:
                    ax.plot([x0, x1], [y0, y1], color="0.55", lw=2.5, zorder=1, solid_capstyle="round")
            else:
                ax.plot([x0, x1], [y0, y1], color="tab:blue", lw=1.2, zorder=1)
                # Arrow head in the middle of the segment, pointing along u -> v.
                mx, my = (x0 + x1) / 2, (y0 + y1) / 2
                dx, dy = (x1 - x0) * 0.12, (y1 - y0) * 0.12
                ax.add_patch(
                    FancyArrowPatch(
                        (mx - dx, my - dy),
                        (mx + dx, my + dy),
                        arrowstyle="-|>",
                        mutation_scale=12,
                        color="tab:blue",
                        lw=1.2,
                        zorder=2,
                    )
                )

        for street in self.streets:
            if len(street.nodes) < 2:
                continue
            (x0, y0), (x1, y1) = xy[street.nodes[0]], xy[street.nodes[1]]
            angle = math.degrees(math.atan2(y1 - y0, x1 - x0))
            if angle > 90 or angle < -90:
                angle -= 180 * math.copysign(1, angle)
            ax.text(
                (x0 + x1) / 2,
                (y0 + y1) / 2,
                street.name,
                fontsize=6,
                color="0.3",
                rotation=angle,
                rotation_mode="anchor",
                ha="center",
                va="bottom",
                style="italic",
                zorder=3,
            )

        ax.scatter(xs, ys, s=14, color="black", zorder=4)
        offset = span * 0.008
        for i, (x, y) in xy.items():
            ax.text(x + offset, y - offset, str(i), fontsize=6, ha="left", va="top", zorder=5)

        sx = [xy[s.node][0] for s in self.stands]
        sy = [xy[s.node][1] for s in self.stands]
        ax.scatter(sx, sy, s=90, marker="s", facecolor="gold", edgecolor="darkorange", zorder=6, label="stand")
        for s in self.stands:
            x, y = xy[s.node]
            ax.text(
                x,
                y + offset * 1.8,
                f"{s.number} {s.name}",
                fontsize=6,
                ha="center",
                va="bottom",
                color="saddlebrown",
                zorder=7,
            )

        if route:
            rx = [xy[n][0] for n in route]
            ry = [xy[n][1] for n in route]
            ax.plot(rx, ry, color="crimson", lw=4, alpha=0.7, zorder=8, label="route")
            ax.scatter([rx[0]], [ry[0]], s=80, color="green", zorder=9, label="start")
            ax.scatter([rx[-1]], [ry[-1]], s=120, marker="*", color="crimson", zorder=9, label="end")

        ax.set_title(
            title or f"{self.name}: {self.n_nodes} nodes, {self.n_stands} stands, {self.total_length() / 1000:.1f} km",
            fontsize=10,
        )
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7)
        margin = span * 0.05
        ax.set_xlim(min(xs) - margin, max(xs) + margin)
        ax.set_ylim(min(ys) - margin, max(ys) + margin * 2)


# -- loading ----------------------------------------------------------------------
def resolve_map(name_or_path: str | os.PathLike) -> Path:
    """A map file path; a bare name such as ``vancouver`` means a built-in map."""
    path = Path(name_or_path)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    return MAPS_DIR / f"{path}.yaml"


def load_map(path: str | os.PathLike) -> CityMap:
    """Read, validate and build a map file; ConfigError lists every problem."""
    path = resolve_map(path)
    return parse_map(load_marked(path), str(path))


def loads_map(text: str, file: str = "<string>") -> CityMap:
    """Like :func:`load_map` for YAML text (tests, generated maps)."""
    return parse_map(loads_marked(text, file), file)


def parse_map(data: Any, file: str = "<memory>") -> CityMap:
    """Validate parsed YAML data (ideally marked, for line numbers) into a map."""
    checker = _MapChecker(file)
    city = checker.check(data)
    if checker.diagnostics:
        raise ConfigError(checker.diagnostics)
    assert city is not None
    return city


# -- validation -------------------------------------------------------------------
class _MapChecker:
    """Walks a map document once, collecting every problem it finds."""

    def __init__(self, file: str):
        self.file = file
        self.diagnostics: list[Diagnostic] = []
        #: Nodes whose name or coordinates were unusable: no lengths are derived from them.
        self.incomplete: set[int] = set()

    # small helpers ------------------------------------------------------------------
    def _at(self, container: Any, key: Any = None, value: bool = False) -> Location:
        loc = where(container, key, value)
        return loc if loc is not None else Location(self.file)

    def error(self, location: Location, message: str) -> None:
        self.diagnostics.append(Diagnostic(location, message))

    def _keys(self, d: dict, spec: dict[str, bool], what: str) -> None:
        for key in d:
            if key not in spec:
                self.error(self._at(d, key), f"unknown key '{key}' in {what}{did_you_mean(key, spec)}; {allowed(spec)}")
        for key, required in spec.items():
            if required and key not in d:
                self.error(self._at(d), f"{what} is missing the required key '{key}'")

    def _mapping(self, container: Any, key: Any, what: str) -> dict | None:
        value = container[key]
        if not isinstance(value, dict):
            self.error(self._at(container, key, value=True), f"{what} must be a mapping, got {_type_name(value)}")
            return None
        return value

    def _list(self, container: dict, key: str, what: str) -> list | None:
        if key not in container:
            return None
        value = container[key]
        if not isinstance(value, list):
            self.error(self._at(container, key, value=True), f"{what} must be a list, got {_type_name(value)}")
            return None
        return value

    def _int(self, d: dict, key: str, what: str) -> int | None:
        if key not in d:
            return None
        value = d[key]
        if isinstance(value, bool) or not isinstance(value, int):
            self.error(self._at(d, key, value=True), f"{what} must be an integer, got {_describe(value)}")
            return None
        return value

    def _number(self, d: dict, key: str, what: str) -> float | None:
        if key not in d:
            return None
        value = d[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.error(self._at(d, key, value=True), f"{what} must be a finite number, got {_describe(value)}")
            return None
        return float(value)

    def _str(self, d: dict, key: str, what: str) -> str | None:
        if key not in d:
            return None
        value = d[key]
        if not isinstance(value, str) or not value.strip():
            self.error(self._at(d, key, value=True), f"{what} must be a non-empty text, got {_describe(value)}")
            return None
        return value

    def _bool(self, d: dict, key: str, what: str, default: bool) -> bool | None:
        if key not in d:
            return default
        value = d[key]
        if not isinstance(value, bool):
            self.error(self._at(d, key, value=True), f"{what} must be true or false, got {_describe(value)}")
            return None
        return value

    # the document --------------------------------------------------------------------
    def check(self, data: Any) -> CityMap | None:
        if not isinstance(data, dict):
            self.error(
                self._at(data) if isinstance(data, list) else Location(self.file, 1, 1),
                f"a map file must be a mapping with the keys {', '.join(_TOP_KEYS)}; got {_type_name(data)}",
            )
            return None
        self._keys(data, _TOP_KEYS, "the map")
        version = self._int(data, "format_version", "format_version")
        if version is not None and version != FORMAT_VERSION:
            self.error(
                self._at(data, "format_version", value=True),
                f"unsupported format_version {version} (this hrlkit reads {FORMAT_VERSION})",
            )
        name = self._str(data, "name", "the map's name")
        if "units" in data and data["units"] != "m":
            self.error(
                self._at(data, "units", value=True), f"units must be 'm' (metres), got {_describe(data['units'])}"
            )
        description = data.get("description", "")
        if not isinstance(description, str):
            self.error(
                self._at(data, "description", value=True), f"description must be text, got {_type_name(description)}"
            )
            description = ""

        before = len(self.diagnostics)
        nodes = self._nodes(data)
        node_problems = len(self.diagnostics) > before
        before = len(self.diagnostics)
        edges, streets = self._streets_and_edges(data, nodes)
        edge_problems = len(self.diagnostics) > before
        stands = self._stands(data, nodes)
        # Connectivity is only meaningful once every node and edge was understood;
        # otherwise a dropped edge would show up as a second, misleading error.
        if nodes and not node_problems and not edge_problems:
            self._connectivity(nodes, edges)
        if self.diagnostics:
            return None
        return CityMap(
            name=name or "",
            nodes={i: nodes[i][0] for i in sorted(nodes)},
            edges=edges,
            stands=stands,
            streets=streets,
            description=description,
            file=self.file,
        )

    def _nodes(self, data: dict) -> dict[int, tuple[Node, Location]]:
        items = self._list(data, "nodes", "nodes")
        if items is None:
            return {}
        nodes: dict[int, tuple[Node, Location]] = {}
        ids_at: list[tuple[int, Location]] = []
        for k, item in enumerate(items):
            if not isinstance(item, dict):
                self.error(self._at(items, k), f"a node must be a mapping {{id, name, x, y}}, got {_type_name(item)}")
                continue
            self._keys(item, _NODE_KEYS, "a node")
            node_id = self._int(item, "id", "a node's id")
            label = f"node {node_id}" if node_id is not None else "a node"
            name = self._str(item, "name", f"the name of {label}")
            x = self._number(item, "x", f"the x of {label}")
            y = self._number(item, "y", f"the y of {label}")
            if node_id is None:
                continue
            loc = self._at(item, "id", value=True)
            if node_id < 1:
                self.error(loc, f"node id {node_id} must be a positive integer (ids run 1..N)")
                continue
            if node_id in nodes:
                self.error(loc, f"duplicate node id {node_id} (first defined at line {nodes[node_id][1].line})")
                continue
            ids_at.append((node_id, loc))
            if name is None or x is None or y is None:
                self.incomplete.add(node_id)
            nodes[node_id] = (Node(node_id, name or "", x or 0.0, y or 0.0), loc)
        # TaxiLoc is a node id and 0 means "between nodes", so ids must be 1..N.
        count = len(ids_at)
        for node_id, loc in ids_at:
            if node_id > count:
                self.error(
                    loc,
                    f"node id {node_id} is out of range: with {count} nodes the ids are 1..{count}, "
                    f"one per node, without gaps",
                )
        return nodes

    def _streets_and_edges(self, data: dict, nodes: dict[int, tuple[Node, Location]]):
        edges: dict[tuple[int, int], Edge] = {}
        marks: dict[tuple[int, int], tuple[Location, str]] = {}
        streets: list[Street] = []

        def add(u: int, v: int, length: float | None, street: str | None, loc: Location, what: str) -> None:
            if u == v:
                self.error(loc, f"{what} goes from node {u} to itself")
                return
            if u not in nodes or v not in nodes or u in self.incomplete or v in self.incomplete:
                return  # reported where the id or the coordinate was read
            if (u, v) in marks:
                first_loc, first_what = marks[(u, v)]
                self.error(
                    loc,
                    f"duplicate edge {u} -> {v}: {what} repeats it "
                    f"(first given by {first_what} at line {first_loc.line})",
                )
                return
            nu, nv = nodes[u][0], nodes[v][0]
            if length is None:
                length = math.hypot(nv.x - nu.x, nv.y - nu.y)
                if length <= 0:
                    self.error(
                        loc,
                        f"edge {u} -> {v} of {what} has zero length: nodes {u} and {v} "
                        f"share the coordinates ({nu.x:g}, {nu.y:g}); move one or give the "
                        f"edge an explicit length under 'edges'",
                    )
                    return
            marks[(u, v)] = (loc, what)
            edges[(u, v)] = Edge(u, v, length, street)

        for k, item in enumerate(self._list(data, "streets", "streets") or []):
            if not isinstance(item, dict):
                self.error(
                    self._at(data["streets"], k),
                    f"a street must be a mapping {{name, oneway, nodes}}, got {_type_name(item)}",
                )
                continue
            self._keys(item, _STREET_KEYS, "a street")
            name = self._str(item, "name", "a street's name")
            what = f"street '{name}'" if name else "a street"
            oneway = self._bool(item, "oneway", f"'oneway' of {what}", default=False)
            ids = self._list(item, "nodes", f"the nodes of {what}")
            if ids is None:
                continue
            if len(ids) < 2:
                self.error(self._at(item, "nodes", value=True), f"{what} must list at least two nodes, got {len(ids)}")
                continue
            valid: list[int | None] = []
            for j, node_id in enumerate(ids):
                loc = self._at(ids, j)
                if isinstance(node_id, bool) or not isinstance(node_id, int):
                    self.error(loc, f"{what} lists {_describe(node_id)}, expected a node id")
                    valid.append(None)
                elif node_id not in nodes:
                    self.error(loc, f"{what} lists unknown node {node_id}{_nearest_id(node_id, nodes)}")
                    valid.append(None)
                else:
                    valid.append(node_id)
            for j in range(len(ids) - 1):
                u, v = valid[j], valid[j + 1]
                if u is None or v is None:
                    continue
                loc = self._at(ids, j)
                add(u, v, None, name, loc, what)
                if oneway is False and u != v and (u, v) in edges:
                    add(v, u, None, name, loc, what)
            if name is not None and oneway is not None and all(i is not None for i in valid):
                streets.append(Street(name, oneway, tuple(valid)))  # type: ignore[arg-type]

        for k, item in enumerate(self._list(data, "edges", "edges") or []):
            loc = self._at(data["edges"], k)
            if not isinstance(item, dict):
                self.error(loc, f"an edge must be a mapping {{from, to, length}}, got {_type_name(item)}")
                continue
            self._keys(item, _EDGE_KEYS, "an edge")
            u = self._int(item, "from", "an edge's 'from'")
            v = self._int(item, "to", "an edge's 'to'")
            name = self._str(item, "name", "an edge's name") if "name" in item else None
            length = self._number(item, "length", "an edge's length")
            if length is not None and length <= 0:
                self.error(
                    self._at(item, "length", value=True), f"edge length must be positive (metres), got {length:g}"
                )
                continue
            for key, node_id in (("from", u), ("to", v)):
                if node_id is not None and node_id not in nodes:
                    self.error(
                        self._at(item, key, value=True),
                        f"edge '{key}' names unknown node {node_id}{_nearest_id(node_id, nodes)}",
                    )
            if u is None or v is None:
                continue
            what = f"edge {u} -> {v}" if name is None else f"edge '{name}'"
            add(u, v, length, name, loc, what)
        return edges, streets

    def _stands(self, data: dict, nodes: dict[int, tuple[Node, Location]]) -> list[Stand]:
        items = self._list(data, "stands", "stands")
        if items is None:
            return []
        stands: list[Stand] = []
        seen_nodes: dict[int, tuple[str, Location]] = {}
        seen_names: dict[str, Location] = {}
        for k, item in enumerate(items):
            if not isinstance(item, dict):
                self.error(self._at(items, k), f"a stand must be a mapping {{node, name}}, got {_type_name(item)}")
                continue
            self._keys(item, _STAND_KEYS, "a stand")
            node_id = self._int(item, "node", "a stand's node")
            name = self._str(item, "name", "a stand's name")
            label = f"stand '{name}'" if name else f"stand {k + 1}"
            if name is not None:
                if name in seen_names:
                    self.error(
                        self._at(item, "name", value=True),
                        f"duplicate stand name '{name}' (first at line {seen_names[name].line})",
                    )
                else:
                    seen_names[name] = self._at(item, "name", value=True)
            if node_id is None:
                continue
            loc = self._at(item, "node", value=True)
            if node_id not in nodes:
                self.error(
                    loc, f"{label} is at node {node_id}, which is not a node of this map{_nearest_id(node_id, nodes)}"
                )
                continue
            if node_id in seen_nodes:
                other, other_loc = seen_nodes[node_id]
                self.error(
                    loc,
                    f"{label} is at node {node_id}, which already has {other} "
                    f"(line {other_loc.line}); one stand per node",
                )
                continue
            seen_nodes[node_id] = (label, loc)
            stands.append(Stand(len(stands) + 1, node_id, name or ""))
        return stands

    def _connectivity(self, nodes: dict[int, tuple[Node, Location]], edges: dict[tuple[int, int], Edge]) -> None:
        order = sorted(nodes, key=lambda i: (nodes[i][1].line or 0, nodes[i][1].column or 0, i))
        root = order[0]
        succ: dict[int, list[int]] = {i: [] for i in nodes}
        pred: dict[int, list[int]] = {i: [] for i in nodes}
        for u, v in edges:
            succ[u].append(v)
            pred[v].append(u)
        forward = _reachable(root, succ)
        backward = _reachable(root, pred)
        root_label = f"node {root} '{nodes[root][0].name}'"
        for missing, verb in (
            ([i for i in order if i not in forward], "cannot be reached from"),
            ([i for i in order if i not in backward], "cannot reach"),
        ):
            if not missing:
                continue
            shown = ", ".join(f"{i} '{nodes[i][0].name}'" for i in missing[:_LIST_LIMIT])
            more = f" and {len(missing) - _LIST_LIMIT} more" if len(missing) > _LIST_LIMIT else ""
            plural = "nodes" if len(missing) > 1 else "node"
            self.error(
                nodes[missing[0]][1], f"the map is not strongly connected: {plural} {shown}{more} {verb} {root_label}"
            )


def _reachable(root: int, neighbours: dict[int, list[int]]) -> set[int]:
    seen = {root}
    stack = [root]
    while stack:
        for m in neighbours[stack.pop()]:
            if m not in seen:
                seen.add(m)
                stack.append(m)
    return seen


def _nearest_id(node_id: int, nodes: Iterable[int]) -> str:
    ids = list(nodes)
    if not ids:
        return ""
    return f" (ids run {min(ids)}..{max(ids)})"


_type_name = type_name


def _describe(value: Any) -> str:
    if isinstance(value, (dict, list)) or value is None:
        return _type_name(value)
    return f"{value!r}"
