"""`hrlkit experiment average-reward`: RAR as published, and with one price of time, on the continuing taxi.

The 5x5 taxi with ``continuing: true`` (a new passenger at another stand as
the last one leaves) has no episodes, so its measure is the gain, the reward
per step; its exact optimum, by relative value iteration on the model
(``Taxi.optimal_gain``), is 0.400. Both methods learn Dietterich's hierarchy
(``taxi5x5.yaml``) undiscounted:

* RAR (a gain per task): ``rar``, as Ghavamzadeh & Mahadevan publish it, each
  task priced at its own gain; Navigate gets the thesis's arrival reward (a
  pseudo-reward of ARRIVAL on reaching its target, Fig. 1.1), without which
  every route has Navigate's gain, −1 per step, and no route is better;
* RAR (one price of time): ``rar_shared_gain``, every task's steps charged at
  the root's gain, with no arrival reward.

Every ``eval_every`` steps the greedy policy's gain is computed exactly on the
model (the expected reward per step over the second half of 2,000 steps from
the 300 starts), so the figures are the policies' own, not rollouts'. A seed
*holds* the optimum from the first evaluation after which every later one is
within 2 % of 0.400. HAR (``har``, one global gain and an external
completion, docs/algorithms.md "HAR") gets the same arrival reward, and the
external completion keyed by (passenger, destination): they fix where each
task exits and what follows it.

The continuing Vancouver hop taxi (``vancouver_hop.yaml`` with ``continuing:
true``, ``--sim hop``) gets the same three rows, every task learning by the
row's learner (Navigate too), Navigate's arrival reward on reaching T. Its
steps last what driving them takes, so its gain is per second; its optimum is
relative value iteration on the simulator's model (``CityHop.optimal_gain``),
and every ``hop_eval_every`` steps the greedy gain is computed exactly there.
``--sim taxi`` or ``--sim hop`` runs one world.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import hrlkit
from hrlkit.experiment import HIERARCHIES, Arm, first_holding, mean_curve, run_arms, stats, write_summary
from hrlkit.plotting import plot_curves

FILE = HIERARCHIES / "taxi5x5.yaml"
CONTINUING = ["simulator.params.continuing=true"]
#: Navigate's arrival reward for the published RAR (any positive value ranks routes: 5, 10, 20, 100 all reach 0.400).
ARRIVAL = 10
METHODS = {
    "RAR (a gain per task)": [
        "defaults.learner=rar",
        f"tasks.Navigate.rewards=[{{when: taxi_at == T, value: {ARRIVAL}}}]",
    ],
    "RAR (one price of time)": ["defaults.learner=rar_shared_gain"],
    # HAR: one global gain, the external completion keyed by what fixes each task's exit and what follows it.
    "HAR": [
        "defaults.learner=har",
        "defaults.params.external_abstraction=[passenger, destination]",
        f"tasks.Navigate.rewards=[{{when: taxi_at == T, value: {ARRIVAL}}}]",
    ],
}
TOLERANCE = 0.02
#: The continuing Vancouver hop taxi: the same methods on vancouver_hop.yaml, Navigate learning by RAR or HAR
#: too (V_Nav's GP is not an average-reward learner), its arrival reward on reaching T; the gain is per second.
HOP_FILE = HIERARCHIES / "vancouver_hop.yaml"
HOP_ARRIVAL = f"tasks.Navigate.rewards=[{{when: TaxiLoc == T, value: {ARRIVAL}}}]"
HOP_METHODS = {
    "RAR (a gain per task)": ["defaults.learner=rar", "tasks.Navigate.learner=rar", HOP_ARRIVAL],
    "RAR (one price of time)": ["defaults.learner=rar_shared_gain", "tasks.Navigate.learner=rar_shared_gain"],
    # What fixes where each task exits and what follows it: the passenger's stand and destination.
    "HAR": [
        "defaults.learner=har",
        "tasks.Navigate.learner=har",
        "defaults.params.external_abstraction=[PassLoc, PassDest]",
        HOP_ARRIVAL,
    ],
}
#: Per world: the hierarchy file, its methods, and what its plot and table call it.
WORLDS = {
    "taxi": (FILE, METHODS, "continuing 5x5 taxi"),
    "hop": (HOP_FILE, HOP_METHODS, "continuing Vancouver hop taxi"),
}


def budget(steps: int, every: int) -> list[str]:
    """The overrides of every run: continuing, ``steps`` primitive steps, an exact evaluation every ``every``."""
    return CONTINUING + [
        # The steps are the budget: a file's episode count (vancouver_hop's 400 of 1,000 steps) must not cut it.
        "training.episodes=null",
        f"training.steps={steps}",
        f"training.eval_every_steps={every}",
        f"training.gain_tolerance={TOLERANCE}",
    ]


def steps_holding(curve: list, level: float) -> float | None:
    """Steps at the first evaluation from which every later one is at ``level`` or above (None: never)."""
    return first_holding(((steps, value) for steps, _, _, value in curve), level)


@dataclass(frozen=True)
class AverageRewardSettings:
    seeds: int = hrlkit.setting(10, "seeds per method")
    quick: bool = hrlkit.setting(False, "8,000 steps per run (smoke test)")
    steps: int = hrlkit.setting(80_000, "training steps per run on the 5x5 taxi", low=1)
    eval_every: int = hrlkit.setting(2_000, "steps between the exact evaluations of the greedy gain (5x5 taxi)", low=1)
    methods: str = hrlkit.setting("", "comma-separated subset of the methods (default: all)")
    sim: str = hrlkit.setting(
        "taxi,hop", "comma-separated worlds (--sim): taxi (the 5x5 taxi), hop (the Vancouver hop taxi)"
    )
    hop_steps: int = hrlkit.setting(60_000, "training steps per run on the hop taxi", low=1)
    hop_eval_every: int = hrlkit.setting(
        10_000, "steps between the exact evaluations on the hop taxi (each takes about 10 s)", low=1
    )


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    s = AverageRewardSettings(**settings)
    from hrlkit.loader import load_hierarchy

    chosen = [m.strip() for m in s.methods.split(",")] if s.methods else None
    out: dict = {}
    summary: dict = {"experiment": "average-reward", "seeds": s.seeds, "quick": s.quick, "arrival_reward": ARRIVAL}
    curves_by_world = {}
    for world in [w.strip() for w in s.sim.split(",") if w.strip()]:
        file, methods, title = WORLDS[world]
        optimum = load_hierarchy(file, CONTINUING).simulator.optimal_gain()
        steps = 8_000 if s.quick else (s.steps if world == "taxi" else s.hop_steps)
        every = s.eval_every if world == "taxi" else s.hop_eval_every
        arms = [
            Arm(
                f"average-reward {world}",
                method,
                file,
                budget(steps, every) + extra,
            )
            for method, extra in methods.items()
            if chosen is None or method in chosen
        ]
        table, curves = _rows(run_arms(arms, s.seeds, Path(out_dir) / world, jobs), optimum, every, steps)
        curves_by_world[world] = (curves, optimum, title)
        summary[world] = {"steps": steps, "optimal_gain": optimum, "level": (1.0 - TOLERANCE) * optimum, "table": table}
        out[world] = {"optimal gain": round(optimum, 4), "methods": _brief(table)}
    for world, (curves, optimum, title) in curves_by_world.items():
        plot_curves(
            curves,
            Path(out_dir) / f"gain_vs_steps_{world}.png",
            "primitive steps",
            f"greedy gain, exact (mean of {s.seeds} seeds)",
            f"{title[0].upper()}{title[1:]}: RAR's and HAR's gain",
            hline=optimum,
            hline_label=f"optimal gain ({optimum:.3f})",
        )
    write_summary(out_dir, summary)
    return {"table": out}


def _rows(per_arm: dict, optimum: float, every: int, steps: int) -> tuple[dict, dict]:
    """Per method: the table's row and the mean curve of its seeds."""
    level = (1.0 - TOLERANCE) * optimum
    table, curves = {}, {}
    for entry in per_arm.values():
        arm, runs = entry["arm"], entry["runs"]
        finals = [r["summary"]["final_eval_return"] for r in runs]
        held = [steps_holding(r["curve"], level) for r in runs]
        table[arm.method] = {
            "steps_holding_within_2pct": stats(held),
            "steps_holding_each": held,
            "final_gain": stats(finals),
            "final_gain_each": [round(g, 4) for g in finals],
            "seeds_within_2pct_at_the_end": sum(g >= level for g in finals),
            "wall_us_per_step": stats([r["summary"].get("wall_us_per_step") for r in runs]),
        }
        curves[arm.method] = mean_curve(runs, list(range(every, steps + 1, every)))
    return table, curves


def _brief(table: dict) -> dict:
    brief = {}
    for m, v in table.items():
        held = v["steps_holding_within_2pct"]
        brief[m] = {
            "seeds holding within 2 %": f"{held['n_reached']}/{held['n']}",
            "median steps": held.get("median"),
            "worst steps": held.get("max"),
            "median final gain": round(v["final_gain"]["median"], 4),
        }
    return brief
