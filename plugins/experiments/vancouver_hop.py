"""`hrlkit experiment vancouver-hop`: flat Q, MAXQ-Q, MB-MAXQ and RAR on the Vancouver map (hop mode).

Every method learns the thesis's taxi on the 61-intersection map with
α = 0.4, γ = 0.999, ε = 0.1 (§4.3; RAR does not discount). The greedy policy
is evaluated on the same 100 sampled (taxi, passenger, destination) starts at
regular intervals, and the experiment reports, per method, the mean greedy
return against simulated driving hours (the training time the taxi spent on
the road, a plot) and the hours after which the greedy return reaches 90 % of
the optimal return and stays there (a table), with the computation time per
primitive step beside it (the thesis's Fig. 4.4 trade-off).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import hrlkit
from hrlkit.experiment import HIERARCHIES, Arm, hours_to_fraction, mean_curve, run_arms, stats, write_summary
from hrlkit.plotting import plot_curves

from .vancouver import world_overrides

#: method -> (hierarchy file, overrides, step budget, quick budget, evaluate every this many steps)
METHODS = {
    "flat Q": ("vancouver_hop_flat.yaml", [], 500_000, 20_000, 25_000),
    "MAXQ-Q": ("vancouver_hop.yaml", ["tasks.Navigate.learner=maxq_q"], 250_000, 10_000, 5_000),
    "RAR": (
        "vancouver_hop.yaml",
        ["defaults.learner=rar_shared_gain", "tasks.Navigate.learner=rar_shared_gain"],
        250_000,
        10_000,
        5_000,
    ),
    "MB-MAXQ": (
        "vancouver_hop.yaml",
        ["defaults.learner=mb_maxq", "tasks.Navigate.learner=mb_maxq"],
        15_000,
        10_000,
        1_000,
    ),
}
FRACTION = 0.9
EVAL_EPISODES = 100


def arms(quick: bool, methods: list[str], world: list[str] | None = None) -> list[Arm]:
    out = []
    for method in methods:
        file, extra, budget, quick_budget, every = METHODS[method]
        steps = quick_budget if quick else budget
        out.append(
            Arm(
                "vancouver-hop",
                method,
                HIERARCHIES / file,
                [
                    f"training.steps={steps}",
                    "training.episodes=null",
                    f"training.eval_every_steps={every}",
                    f"training.eval_episodes={EVAL_EPISODES}",
                ]
                + list(world or [])
                + extra,
            )
        )
    return out


@dataclass(frozen=True)
class VancouverHopSettings:
    seeds: int = hrlkit.setting(10, "seeds per method")
    quick: bool = hrlkit.setting(False, "small budgets (smoke test)")
    methods: str = hrlkit.setting("flat Q,MAXQ-Q,RAR,MB-MAXQ", "comma-separated subset of the methods")
    map: str = hrlkit.setting("", "a map file to run on instead of Vancouver; the optimum is its own")


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    s = VancouverHopSettings(**settings)
    seeds, quick, methods = s.seeds, s.quick, s.methods
    chosen = [m.strip() for m in methods.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in METHODS]
    if unknown:
        raise hrlkit.RunError(f"--methods: unknown method(s) {', '.join(unknown)}; allowed: {', '.join(METHODS)}")
    map_file = s.map
    per_arm = run_arms(arms(quick, chosen, world_overrides(map_file)), seeds, out_dir, jobs)
    table, curves = {}, {}
    optimum = None
    for _label, entry in per_arm.items():
        arm, runs = entry["arm"], entry["runs"]
        s = [r["summary"] for r in runs]
        # The yardstick of the evaluation's own 100 sampled starts (not the mean over every start).
        optimum = s[0].get("optimal_return_of_eval", s[0]["optimal_return"])
        target = FRACTION * optimum
        hours = [hours_to_fraction(r["curve"], target) for r in runs]
        table[arm.method] = {
            "hours_to_90pct": stats(hours),
            "steps_to_90pct": stats([_steps_at(r["curve"], h) for r, h in zip(runs, hours)]),
            "final_eval_return": stats([x["final_eval_return"] for x in s]),
            "wall_us_per_step": stats([x.get("wall_us_per_step") for x in s]),
            "training_hours": stats([x["sim_seconds"] / 3600.0 for x in s]),
            "policy_bytes": stats([x["policy_bytes"] for x in s]),
        }
        top = max(p[1] for r in runs for p in r["curve"]) / 3600.0
        grid = [h * 3600.0 for h in _grid(top)]
        curves[arm.method] = [(x / 3600.0, y) for x, y in mean_curve(runs, grid, x_index=1)]
    ratios = {}
    for slow in ("flat Q", "MAXQ-Q", "RAR"):
        for fast in ("MAXQ-Q", "RAR", "MB-MAXQ"):
            if slow == fast or slow not in table or fast not in table:
                continue
            a = table[slow]["hours_to_90pct"].get("median")
            b = table[fast]["hours_to_90pct"].get("median")
            if a and b:
                ratios[f"{slow} / {fast} (median hours to 90%)"] = round(a / b, 2)
    plot_curves(
        curves,
        Path(out_dir) / "return_vs_hours.png",
        "simulated driving hours",
        f"greedy return (mean of {seeds} seeds, {EVAL_EPISODES} starts)",
        "Vancouver taxi (hop mode): greedy policy vs driving time",
        hline=optimum,
        logx=True,
    )
    summary = {
        "experiment": "vancouver-hop",
        "seeds": seeds,
        "quick": quick,
        "map": map_file or "vancouver",
        "optimal_return": optimum,
        "fraction": FRACTION,
        "table": table,
        "ratios": ratios,
    }
    write_summary(out_dir, summary)
    brief = {
        m: {
            "median_hours_to_90pct": _round(v["hours_to_90pct"].get("median")),
            "seeds_reaching_90pct": f"{v['hours_to_90pct']['n_reached']}/{v['hours_to_90pct']['n']}",
            "median_final_return": _round(v["final_eval_return"].get("median")),
            "median_us_per_step": _round(v["wall_us_per_step"].get("median")),
        }
        for m, v in table.items()
    }
    return {"table": {"methods": brief, "ratios": ratios, "optimal_return": _round(optimum)}}


def _steps_at(curve: list, hours: float | None) -> int | None:
    if hours is None:
        return None
    for steps, seconds, _, _ in curve:
        if seconds / 3600.0 >= hours:
            return steps
    return None


def _grid(top_hours: float) -> list[float]:
    """Log-spaced hours from 1 to top (the curves span three decades)."""
    out, h = [], 1.0
    while h < top_hours * 1.05:
        out.append(h)
        h *= 1.15
    return out + [top_hours]


def _round(x):
    return None if x is None else round(x, 2)
