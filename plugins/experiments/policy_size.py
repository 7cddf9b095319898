"""`hrlkit experiment policy-size`: the size of the stored final policy (thesis Table 2.1).

Each hierarchy is trained once (seed 0) and the tables its learners hold at
the end are counted: 4 bytes per stored value, as the thesis counts. The
table is printed beside the thesis's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import hrlkit
from hrlkit.experiment import HIERARCHIES, Arm, run_arms, write_summary

from .vancouver import world_overrides

#: label -> (hierarchy file, thesis bytes, budget overrides, quick overrides)
ROWS = {
    "5x5 Taxi flat": ("taxi5x5_flat.yaml", 12_200, ["training.steps=200000"], ["training.steps=20000"]),
    "5x5 Taxi hierarchical": ("taxi5x5.yaml", None, ["training.steps=60000"], ["training.steps=10000"]),
    "Vancity flat": ("vancouver_hop_flat.yaml", 1_417_152, ["training.steps=1000000"], ["training.steps=20000"]),
    "Vancity hierarchical": (
        "vancouver_hop.yaml",
        18_668,
        ["training.steps=300000", "tasks.Navigate.learner=maxq_q"],
        ["training.steps=20000", "tasks.Navigate.learner=maxq_q"],
    ),
}


@dataclass(frozen=True)
class PolicySizeSettings:
    quick: bool = hrlkit.setting(False, "small budgets")
    map: str = hrlkit.setting("", "a map file for the Vancity rows instead of Vancouver")


def full_table(arm: Arm) -> tuple[int | None, str]:
    """(values the arm's learners could store, over which states): reachable ones on a model, else the
    declared ranges of the simulator's variables (the thesis's count)."""
    from hrlkit.exact import full_table_sizes
    from hrlkit.loader import load_hierarchy

    h = load_hierarchy(arm.file, arm.overrides)
    model = h.simulator.model()
    sizes = full_table_sizes(h, model)
    over = "reachable states" if model is not None else "declared ranges"
    if sizes is None or any(v is None for v in sizes.values()):
        return None, over
    return sum(v for v in sizes.values() if v is not None), over


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    opts = PolicySizeSettings(**settings)
    quick, world = opts.quick, world_overrides(opts.map)
    arms = [
        Arm(
            "policy-size",
            label,
            HIERARCHIES / file,
            (quick_o if quick else budget)
            + ["training.episodes=null", "training.eval_every_steps=0", "training.eval_episodes=50"]
            + (world if file.startswith("vancouver") else []),
        )
        for label, (file, _, budget, quick_o) in ROWS.items()
    ]
    per_arm = run_arms(arms, 1, out_dir, jobs)
    table = {}
    for arm, (label, (file, thesis, _, _)) in zip(arms, ROWS.items()):
        s = per_arm[f"policy-size / {label}"]["runs"][0]["summary"]
        full, over = full_table(arm)
        table[label] = {
            "hierarchy": file,
            "policy_bytes": s["policy_bytes"],
            "thesis_bytes": thesis,
            "stored_values": sum(s["policy_values"].values()),
            "full_table_values": full,
            "full_table_bytes": None if full is None else 4 * full,
            "full_table_over": over,
            "primitive_steps": s["primitive_steps"],
            "final_eval_return": s["final_eval_return"],
        }
    summary = {
        "experiment": "policy-size",
        "quick": quick,
        "map": opts.map or "vancouver",
        "table": table,
        "note": "bytes = 4 per value the learners hold after training (visited entries only); the full table: "
        "every entry some state fills (hrlkit.exact.full_table_sizes)",
    }
    write_summary(out_dir, summary)
    return summary
