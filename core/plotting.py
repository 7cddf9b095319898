"""Plots of what happened: learning curves of a run and of an experiment.

matplotlib is used with the Agg backend (no screen needed). Every function
returns the paths it wrote, or [] when matplotlib is missing.
"""

from __future__ import annotations

import csv
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:  # pragma: no cover
    from .hierarchy import Hierarchy


def pyplot() -> ModuleType | None:
    """matplotlib.pyplot on the Agg backend (no screen needed), or None when matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        return plt
    except ImportError:
        return None


def plot_run(run_dir: Path, hierarchy: Hierarchy | None = None) -> list[Path]:
    """learning_curve.png: episode return and greedy evaluation vs primitive steps."""
    plt = pyplot()
    if plt is None:
        return []
    run_dir = Path(run_dir)
    with open(run_dir / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return []
    out_dir = run_dir / "plots"
    out_dir.mkdir(exist_ok=True)
    steps = [int(r["primitive_steps"]) for r in rows]
    rets = [float(r["return"]) for r in rows]
    ev = [(int(r["primitive_steps"]), float(r["eval_return"])) for r in rows if r["eval_return"] not in ("", None)]
    # Evaluations some of whose episodes ran into the step limit (older runs have no such column: none marked).
    cut = [
        (int(r["primitive_steps"]), float(r["eval_return"]))
        for r in rows
        if r["eval_return"] not in ("", None)
        and r.get("eval_completed") not in ("", None)
        and float(r["eval_completed"]) < 1.0
    ]
    fig, ax = plt.subplots(figsize=(7, 4))
    window = max(1, len(rets) // 50)
    smooth = [
        sum(rets[max(0, i - window + 1) : i + 1]) / len(rets[max(0, i - window + 1) : i + 1]) for i in range(len(rets))
    ]
    ax.plot(steps, smooth, lw=1, alpha=0.7, label=f"training return ({window}-episode mean)")
    if ev:
        ax.plot([e[0] for e in ev], [e[1] for e in ev], "o-", ms=3, label="greedy evaluation")
    if hierarchy is not None:
        opt = hierarchy.simulator.optimal_return()
        if opt is not None:
            ax.axhline(opt, color="k", ls="--", lw=1, label=f"optimal {opt:.2f}")
    ax.set_xlabel("primitive steps")
    ax.set_ylabel("return")
    ax.set_title(run_dir.name)
    lo = min([e[1] for e in ev] + smooth) if ev else min(smooth)
    hi = max([e[1] for e in ev] + smooth) if ev else max(smooth)
    if hierarchy is not None and hierarchy.simulator.optimal_return() is not None:
        hi = max(hi, cast(float, hierarchy.simulator.optimal_return()))  # not None: tested just above
    bottom = max(lo, hi - 10 * max(1.0, abs(hi))) - 1
    ax.set_ylim(bottom, hi + 0.1 * max(1.0, abs(hi)))
    if cut:
        ax.plot([c[0] for c in cut], [max(c[1], bottom) for c in cut], "x", color="tab:red", ms=6,
                label="evaluation cut at the step limit")  # fmt: skip
    below = [e for e in ev if e[1] < bottom]
    if below:  # off the axis: drawn on its edge, so that no evaluation is hidden
        ax.plot([e[0] for e in below], [bottom] * len(below), "v", color="tab:purple", ms=6, clip_on=False,
                label=f"evaluation below the axis (lowest {min(e[1] for e in below):.4g})")  # fmt: skip
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path = out_dir / "learning_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


#: One line style and marker per method, in turn: curves that lie on each other stay told apart.
STYLES = ["-", "--", "-.", ":"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]


def _save(plt: Any, fig: Any, ax: Any, path: Path, title: str) -> Path:
    """Title, legend and layout, then the PNG (its folder made); the figure is closed."""
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_curves(
    curves: dict[str, list[tuple[float, float]]],
    path: Path,
    xlabel: str,
    ylabel: str,
    title: str,
    hline: float | None = None,
    hline_label: str = "optimal",
    logx: bool = False,
    floor: float | None = None,
) -> list[Path]:
    """One line per method: curves = {label: [(x, y), ...]} (already averaged).

    ``floor``: the values were clipped there before averaging; a line and its legend say so.
    """
    plt = pyplot()
    if plt is None:
        return []
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ys: list[float] = []
    for k, (label, pts) in enumerate(curves.items()):
        if pts:
            # Its own line style and markers, a little transparent: a curve lying on another stays visible.
            every = max(1, len(pts) // 8)  # markers staggered between methods: equal curves still show each
            ax.plot([p[0] for p in pts], [p[1] for p in pts], lw=1.5, alpha=0.85, ls=STYLES[k % len(STYLES)],
                    marker=MARKERS[k % len(MARKERS)], markevery=(k * every // max(1, len(curves)), every), ms=4,
                    label=label)  # fmt: skip
            ys += [p[1] for p in pts]
    if hline is not None:
        ax.axhline(hline, color="k", ls="--", lw=1, label=f"{hline_label} {hline:.2f}")
    if floor is not None and ys and min(ys) <= floor + 1e-9:
        ax.axhline(floor, color="grey", ls=":", lw=1, label=f"evaluations below {floor:g} counted as {floor:g}")
    top = max(ys + ([hline] if hline is not None else [])) if ys else None
    if top is not None and min(ys) < top - 20 * max(1.0, abs(top)):
        # One method's far-off values would squash the rest into a line: linear near the top, logarithmic below.
        ax.set_yscale("symlog", linthresh=max(1.0, abs(top)))
        ax.set_ylabel(f"{ylabel} (symlog below {-max(1.0, abs(top)):.3g})")
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    if ax.get_yscale() != "symlog":
        ax.set_ylabel(ylabel)
    return [_save(plt, fig, ax, path, title)]


def plot_route(run_dir: Path, hierarchy: Hierarchy) -> list[Path]:
    """route.png: one greedy episode drawn by the simulator (``draw_route``), e.g. a delivery on a city map."""
    sim = hierarchy.simulator
    if not sim.draws_routes or pyplot() is None:
        return []
    from .training import evaluate

    result = evaluate(hierarchy, hierarchy.training, episodes=1, record=1)
    if not result["routes"]:
        return []
    states = result["routes"][0]
    title = f"{hierarchy.name}: greedy episode, return {result['mean_return']:.1f}"
    try:
        best = sim.optimal_return_from(states[0])
    except (ValueError, KeyError, IndexError):
        best = None
    if best is not None:
        title += f" (optimal {best:.1f})"
    out = Path(run_dir) / "plots"
    out.mkdir(exist_ok=True)
    return [Path(sim.draw_route(out / "route.png", states, title=title))]


def plot_runs(groups: dict[str, list[list[tuple[int, float]]]], path: Path, title: str = "") -> Path | None:
    """Several runs on one axis: per group, the mean greedy evaluation over its runs and a min–max band.

    ``groups`` maps a label to each run's evaluations [(primitive steps, return), ...]; a run counts from its
    first evaluation on, with its last evaluation held until its next.
    """
    plt = pyplot()
    if plt is None:
        return None
    top = max((pts[-1][0] for runs in groups.values() for pts in runs if pts), default=0)
    if top <= 0:
        return None
    grid = [top * (i + 1) / 60 for i in range(60)]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, (label, runs) in enumerate(groups.items()):
        xs, mean, lo, hi = [], [], [], []
        for x in grid:
            vals = [next(v for s_, v in reversed(pts) if s_ <= x) for pts in runs if pts and pts[0][0] <= x]
            if vals:
                xs.append(x)
                mean.append(sum(vals) / len(vals))
                lo.append(min(vals))
                hi.append(max(vals))
        if not xs:
            continue
        (line,) = ax.plot(xs, mean, lw=1.5, ls=STYLES[k % len(STYLES)], label=f"{label} (mean of {len(runs)})")
        if len(runs) > 1:
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.18, lw=0, label=f"{label}: min–max")
    ax.set_xlabel("primitive steps")
    ax.set_ylabel("greedy evaluation")
    return _save(plt, fig, ax, path, title)
