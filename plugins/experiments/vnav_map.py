"""`hrlkit experiment vnav-map`: the GP estimate of V_Nav after one route (thesis Fig. 4.5 / 4.6).

By default a 5x5 grid of two-way streets 25 m apart (x, y in {25, ..., 125}
m). The taxi (hop mode) drives one route from (50, 100) to the target
(125, 25); the V_Nav learner of the Navigate task (plugins/learners/vnav.py)
records it exactly as in training: one update per intersection and the
back-propagation of the return on arrival. Its data then hold 7
observations for this target: the 6 intersections of the route and the
seed V(T, T) = 0. The experiment draws the GP mean mu(x_C, y_C, x_T, y_T)
over the map for a small and a large kernel width (same data), the
intersections' estimates, and the route, with the data's mean as the GP's
prior mean (``mean: data``), so that the figures show the kernel alone.

With ``--map FILE`` the same is done on that map: the route is a shortest
path between the two stands farthest apart (in hops), and the widths are the
same multiples of the map's median street length (0.6 and 1.8; 15 and 45 m
on the grid).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import hrlkit
from hrlkit.experiment import HIERARCHIES, write_summary
from hrlkit.learner import ChildAction, Transition
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.city import CityMap, load_map

from .vancouver import world_overrides

SPACING, SIZE = 25.0, 5
START, TARGET = (50.0, 100.0), (125.0, 25.0)
#: The route driven: right, down, right, down, right, down (6 hops, 7 intersections with the start).
ROUTE = [(50, 100), (75, 100), (75, 75), (100, 75), (100, 50), (125, 50), (125, 25)]
#: Kernel width k as a multiple of the median street length (the grid's 25 m: k = 15 m and 45 m).
WIDTHS = {"small": 0.6, "large": 1.8}


@dataclass(frozen=True)
class Route:
    """The map, the route driven on it (node ids, start first, target last) and the start state."""

    map_file: Path
    map: CityMap
    nodes: list[int]
    start_state: tuple

    @property
    def start(self) -> int:
        return self.nodes[0]

    @property
    def target(self) -> int:
        return self.nodes[-1]


def grid_route(out_dir: Path) -> Route:
    """The thesis's 5x5 grid and route; passenger at the target stand (1), going to the start stand (2)."""
    map_file = out_dir / "grid5x5.yaml"
    map_file.write_text(grid_map_yaml())
    nodes = [node_id(x, y) for x, y in ROUTE]
    return Route(map_file, load_map(map_file), nodes, (nodes[0], 1, 2, False, True))


def map_route(map_file: Path) -> Route:
    """A shortest path between the two stands farthest apart in hops: the passenger waits at its end."""
    city = load_map(map_file)
    if city.n_stands < 2:
        raise hrlkit.RunError(f"--map: {map_file} has {city.n_stands} stand(s); vnav-map needs two")
    hops = city.shortest_paths(lambda _edge: 1.0)
    pairs = [(a, b) for a in city.stands for b in city.stands if a is not b]
    to, fro = max(pairs, key=lambda ab: (hops.distance(ab[1].node, ab[0].node), -ab[0].number, -ab[1].number))
    nodes = city.shortest_paths().path(fro.node, to.node)
    return Route(map_file, city, nodes, (fro.node, to.number, fro.number, False, True))


def grid_map_yaml() -> str:
    """The 5x5 grid as a map file: node (i, j) at (25 (i + 1), 25 (j + 1)), id 5 j + i + 1."""
    lines = ["format_version: 1", "name: V_Nav grid 5x5, 25 m", "nodes:"]
    for j in range(SIZE):
        for i in range(SIZE):
            lines.append(
                f"  - {{id: {SIZE * j + i + 1}, name: n{i}{j}, x: {SPACING * (i + 1)}, y: {SPACING * (j + 1)}}}"
            )
    lines.append("streets:")
    for j in range(SIZE):
        ids = ", ".join(str(SIZE * j + i + 1) for i in range(SIZE))
        lines.append(f"  - {{name: row {j}, nodes: [{ids}]}}")
    for i in range(SIZE):
        ids = ", ".join(str(SIZE * j + i + 1) for j in range(SIZE))
        lines.append(f"  - {{name: column {i}, nodes: [{ids}]}}")
    lines += [
        "stands:",
        f"  - {{node: {node_id(*TARGET)}, name: Target}}",
        f"  - {{node: {node_id(*START)}, name: Start}}",
    ]
    return "\n".join(lines) + "\n"


def node_id(x: float, y: float) -> int:
    return SIZE * (int(round(y / SPACING)) - 1) + int(round(x / SPACING))


def learn_route(route: Route, width: float):
    """Build the hop-mode hierarchy with V_Nav at kernel width ``width`` metres and record the route."""
    h = load_hierarchy(
        HIERARCHIES / "vancouver_hop.yaml",
        [
            f"simulator.params.map_file={route.map_file}",
            "tasks.Navigate.learner.name=vnav",
            f"tasks.Navigate.learner.params.lengthscale={width}",
            f"tasks.Navigate.learner.params.lengthscale_end={width}",
            # The figures compare kernel widths: with the data's mean, what spreads is the observations alone
            # (V_Nav's default mean, learned on the distance still to go, adds its trend everywhere).
            "tasks.Navigate.learner.params.mean=data",
        ],
    )
    sim, nav_node = h.simulator, h.nodes["Navigate"]
    nav = nav_node.learner
    s = sim.reset(np.random.default_rng(0), start=route.start_state)
    p = (route.target,)
    nav.task_started(s, p, False)
    hop = next(spec for spec in nav_node.children)
    for wp in route.nodes[1:]:
        s2, r, _, _ = sim.step(sim.action_index("Hop"), (wp,))
        a = ChildAction(hop.node, (wp,), (hop.slot, wp), hop.slot)
        nav.update(Transition(p, a, [s], [r], s2, nav_node.terminated(s2, p)))
        s = s2
    nav.task_ended([], [], p, True)
    nav.flush()
    return h, nav


def surface(nav, route: Route, n: int = 121):
    """The GP mean over the map's bounding box (a margin of a tenth around it), clipped at 0."""
    xy = route.map.coords
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.1 * float(max(hi - lo)) + 1.0
    xs, ys = np.linspace(lo[0] - pad, hi[0] + pad, n), np.linspace(lo[1] - pad, hi[1] + pad, n)
    X, Y = np.meshgrid(xs, ys)
    t = route.map.nodes[route.target]
    pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, t.x), np.full(X.size, t.y)])
    mu = nav.gp.predict(pts, return_var=False).reshape(X.shape)
    return xs, ys, np.minimum(mu, 0.0)


def plot(out: Path, label: str, width: float, grid, obs, route: Route) -> Path:
    from hrlkit.plotting import pyplot

    xs, ys, mu = grid
    nodes = route.map.nodes
    start, target = nodes[route.start], nodes[route.target]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    im = ax.pcolormesh(xs, ys, mu, shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label="GP mean of V_Nav (reward)")
    ax.scatter([n.x for n in nodes.values()], [n.y for n in nodes.values()], c="white", s=12, zorder=3)
    ax.plot([nodes[i].x for i in route.nodes], [nodes[i].y for i in route.nodes], "w-", lw=1.5, zorder=2)
    for (x, y), v in obs:
        ax.scatter([x], [y], c="red", s=30, zorder=4)
        ax.annotate(f"{v:.1f}", (x, y), textcoords="offset points", xytext=(4, 4), color="white", fontsize=8)
    ax.scatter(
        [start.x],
        [start.y],
        marker="o",
        s=90,
        facecolors="none",
        edgecolors="orange",
        lw=2,
        zorder=5,
        label=f"start ({start.x:g}, {start.y:g})",
    )
    ax.scatter(
        [target.x], [target.y], marker="*", s=160, c="orange", zorder=5, label=f"target ({target.x:g}, {target.y:g})"
    )
    ax.set_xlabel("x_C (m)")
    ax.set_ylabel("y_C (m)")
    ax.set_aspect("equal")
    ax.set_title(f"V_Nav GP estimate, {label} kernel width k = {width:g} m, {len(obs)} observations", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    path = out / f"vnav_map_{label}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def landmarks(route: Route) -> dict[str, int]:
    """The start, the unvisited node nearest to it and the node farthest from the route (ties: lower id)."""
    xy = route.map.nodes
    on = set(route.nodes)

    def gap(i: int, j: int) -> float:
        return float(np.hypot(xy[i].x - xy[j].x, xy[i].y - xy[j].y))

    off = [i for i in sorted(xy) if i not in on]
    near = min(off, key=lambda i: gap(i, route.start)) if off else route.start
    far = max(sorted(xy), key=lambda i: (min(gap(i, j) for j in on), -i))
    return {"start": route.start, "nearest unvisited node": near, "farthest node from the route": far}


@dataclass(frozen=True)
class VnavMapSettings:
    quick: bool = hrlkit.setting(False, "a coarser heat map")
    map: str = hrlkit.setting("", "a map file instead of the 5x5 grid (route between its two farthest stands)")


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    opts = VnavMapSettings(**settings)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    world = world_overrides(opts.map)
    route = map_route(Path(world[0].split("=", 1)[1])) if world else grid_route(out_dir)
    xy = route.map.nodes
    scale = route.map.median_street_length()
    where = {name: f"({xy[i].x:g}, {xy[i].y:g})" for name, i in landmarks(route).items()}
    table, images = {}, []
    for label, multiple in WIDTHS.items():
        width = round(multiple * scale, 6)
        h, nav = learn_route(route, width)
        keys = [k for k in nav.index if k[1] == route.target]
        obs = sorted((((xy[c].x, xy[c].y), float(nav.gp.y[nav.index[(c, t)]])) for c, t in keys), key=lambda o: o[1])
        est = {f"({n.x:g}, {n.y:g})": round(nav.V(i, route.target), 3) for i, n in sorted(xy.items())}
        grid = surface(nav, route, 41 if opts.quick else 121)
        images.append(str(plot(out_dir, label, width, grid, obs, route)))
        table[label] = {
            "kernel_width_m": width,
            "observations": len(obs),
            "observed": {f"({x:g}, {y:g})": round(v, 3) for (x, y), v in obs},
            "estimate_at_intersections": est,
        }
    summary = {
        "experiment": "vnav-map",
        "map": opts.map or "5x5 grid, 25 m",
        "median_street_length_m": scale,
        "route": [(xy[i].x, xy[i].y) for i in route.nodes],
        "target": (xy[route.target].x, xy[route.target].y),
        "landmarks": where,
        "table": table,
        "images": images,
    }
    write_summary(out_dir, summary)
    (out_dir / "estimates.json").write_text(json.dumps(table, indent=2) + "\n")
    brief = {
        label: {"kernel_width_m": t["kernel_width_m"], "observations": t["observations"]}
        | {f"V at {name} {at}": t["estimate_at_intersections"][at] for name, at in where.items()}
        for label, t in table.items()
    }
    return {"table": brief, "landmarks": where, "images": images}
