"""`hrlkit experiment vnav-map`: the GP estimate of V_Nav after one route (thesis Fig. 4.5 / 4.6).

A 5x5 grid of two-way streets 25 m apart (x, y in {25, ..., 125} m). The
taxi (hop mode) drives one route from (50, 100) to the target (125, 25);
the V_Nav learner of the Navigate task (plugins/learners/vnav.py) records
it exactly as in training: one update per intersection and the
back-propagation of the return on arrival. Its data then hold 7
observations for this target: the 6 intersections of the route and the
seed V(T, T) = 0. The experiment draws the GP mean mu(x_C, y_C, 125, 25)
over the map for a small and a large kernel width (same data), the
intersections' estimates, and the route.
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

SPACING, SIZE = 25.0, 5
START, TARGET = (50.0, 100.0), (125.0, 25.0)
#: The route driven: right, down, right, down, right, down (6 hops, 7 intersections with the start).
ROUTE = [(50, 100), (75, 100), (75, 75), (100, 75), (100, 50), (125, 50), (125, 25)]
WIDTHS = {"small": 15.0, "large": 45.0}  # kernel width k in metres (grid spacing 25 m)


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


def learn_route(map_file: Path, width: float):
    """Build the hop-mode hierarchy with V_Nav at kernel width ``width`` and record the route."""
    h = load_hierarchy(
        HIERARCHIES / "vancouver_hop.yaml",
        [
            f"simulator.params.map_file={map_file}",
            "tasks.Navigate.learner.name=vnav",
            f"tasks.Navigate.learner.params.lengthscale={width}",
            f"tasks.Navigate.learner.params.lengthscale_end={width}",
        ],
    )
    sim, nav_node = h.simulator, h.nodes["Navigate"]
    nav = nav_node.learner
    target = node_id(*TARGET)
    # Passenger at the target stand (1), going to the start stand (2): Get navigates to the target.
    s = sim.reset(np.random.default_rng(0), start=(node_id(*START), 1, 2, False, True))
    p = (target,)
    nav.task_started(s, p, False)
    hop = next(spec for spec in nav_node.children)
    for (_x0, _y0), (x1, y1) in zip(ROUTE, ROUTE[1:]):
        wp = node_id(x1, y1)
        s2, r, _, _ = sim.step(sim.action_index("Hop"), (wp,))
        a = ChildAction(hop.node, (wp,), (hop.slot, wp), hop.slot)
        nav.update(Transition(p, a, [s], [r], s2, nav_node.terminated(s2, p)))
        s = s2
    nav.task_ended([], [], p, True)
    nav.flush()
    return h, nav, target


def surface(nav, target: int, n: int = 121):
    xs = np.linspace(0.0, 150.0, n)
    X, Y = np.meshgrid(xs, xs)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, TARGET[0]), np.full(X.size, TARGET[1])])
    mu = nav.gp.predict(pts, return_var=False).reshape(X.shape)
    return xs, np.minimum(mu, 0.0)


def plot(out: Path, label: str, width: float, xs, mu, obs, nodes) -> Path:
    from hrlkit.plotting import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    im = ax.pcolormesh(xs, xs, mu, shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label="GP mean of V_Nav (reward)")
    gx = [x for x, _ in nodes]
    gy = [y for _, y in nodes]
    ax.scatter(gx, gy, c="white", s=12, zorder=3)
    ax.plot([x for x, _ in ROUTE], [y for _, y in ROUTE], "w-", lw=1.5, zorder=2)
    for (x, y), v in obs:
        ax.scatter([x], [y], c="red", s=30, zorder=4)
        ax.annotate(f"{v:.1f}", (x, y), textcoords="offset points", xytext=(4, 4), color="white", fontsize=8)
    ax.scatter(
        [START[0]],
        [START[1]],
        marker="o",
        s=90,
        facecolors="none",
        edgecolors="orange",
        lw=2,
        zorder=5,
        label="start (50, 100)",
    )
    ax.scatter([TARGET[0]], [TARGET[1]], marker="*", s=160, c="orange", zorder=5, label="target (125, 25)")
    ax.set_xlabel("x_C (m)")
    ax.set_ylabel("y_C (m)")
    ax.set_aspect("equal")
    ax.set_title(f"V_Nav GP estimate, {label} kernel width k = {width:g} m, 7 observations", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    path = out / f"vnav_map_{label}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class VnavMapSettings:
    quick: bool = hrlkit.setting(False, "a coarser heat map")


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    quick = VnavMapSettings(**settings).quick
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    map_file = out_dir / "grid5x5.yaml"
    map_file.write_text(grid_map_yaml())
    table, images = {}, []
    for label, width in WIDTHS.items():
        h, nav, target = learn_route(map_file, width)
        keys = [k for k in nav.index if k[1] == target]
        xy = h.simulator.map.nodes
        obs = sorted((((xy[c].x, xy[c].y), float(nav.gp.y[nav.index[(c, t)]])) for c, t in keys), key=lambda o: o[1])
        nodes = [(n.x, n.y) for n in xy.values()]
        est = {f"({n.x:g}, {n.y:g})": round(nav.V(i, target), 3) for i, n in sorted(xy.items())}
        xs, mu = surface(nav, target, 41 if quick else 121)
        images.append(str(plot(out_dir, label, width, xs, mu, obs, nodes)))
        table[label] = {
            "kernel_width_m": width,
            "observations": len(obs),
            "observed": {f"({x:g}, {y:g})": round(v, 3) for (x, y), v in obs},
            "estimate_at_intersections": est,
        }
    summary = {"experiment": "vnav-map", "route": ROUTE, "target": TARGET, "table": table, "images": images}
    write_summary(out_dir, summary)
    (out_dir / "estimates.json").write_text(json.dumps(table, indent=2) + "\n")
    brief = {
        label: {
            "kernel_width_m": t["kernel_width_m"],
            "observations": t["observations"],
            "V at start (50, 100)": t["estimate_at_intersections"]["(50, 100)"],
            "V at far corner (25, 125)": t["estimate_at_intersections"]["(25, 125)"],
            "V at (125, 125), off the route": t["estimate_at_intersections"]["(125, 125)"],
        }
        for label, t in table.items()
    }
    return {"table": brief, "images": images}
