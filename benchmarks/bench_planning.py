"""MB-MAXQ's planning with its shortcuts beside the path before them, in one run (issue 16, item 1).

    python benchmarks/bench_planning.py [--repeat 3]

Each world is trained with ``shortcuts: true`` (the default) and ``shortcuts:
false`` (every target computed afresh at every backup, what MB-MAXQ did
before), interleaved, ``--repeat`` times each. Planning time is what the
learners' ``task_ended`` took (where MB-MAXQ plans); per primitive step, as
medians. Both variants must learn the same episodes (checked here too), so
the ratio is the same work done for less.

Worlds: the 5x5 taxi (Dietterich's hierarchy, 20,000 steps) and the Vancouver
hop map (MB-MAXQ at every task as in the ``vancouver-hop`` experiment, 15,000
steps, the experiment's budget).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import hrlkit
from hrlkit.plugins.learners.mb_maxq import MBMaxQ

WORLDS = {
    "5x5 taxi": ("taxi5x5", {"training__steps": 20_000}),
    "Vancouver hop map": (
        "vancouver_hop",
        {"training__steps": 15_000, "training__episodes": None, "tasks__Navigate__learner": "mb_maxq"},
    ),
}


def run_once(source: str, overrides: dict, shortcuts: bool) -> tuple[float, float, list]:
    """(planning seconds, whole training seconds, episode returns) of one training run."""
    planning = [0.0]
    original = MBMaxQ.task_ended

    def timed(self, trajectory, rewards, p, done):
        t0 = time.perf_counter()
        original(self, trajectory, rewards, p, done)
        planning[0] += time.perf_counter() - t0

    MBMaxQ.task_ended = timed  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        run = hrlkit.train(
            source,
            defaults__learner="mb_maxq",
            defaults__params__shortcuts=shortcuts,
            training__eval_every_steps=0,
            seed=0,
            **overrides,
        )
        total = time.perf_counter() - t0
    finally:
        MBMaxQ.task_ended = original  # type: ignore[method-assign]
    return planning[0], total, [r["return"] for r in run.metrics]


def main(repeat: int = 3) -> dict:
    out = {}
    for world, (source, overrides) in WORLDS.items():
        steps = overrides["training__steps"]
        times: dict[bool, list] = {True: [], False: []}
        returns = {}
        for _ in range(repeat):
            for shortcuts in (False, True):  # interleaved: the machine's drift falls on both
                plan, total, rets = run_once(source, overrides, shortcuts)
                times[shortcuts].append((plan, total))
                returns[shortcuts] = rets
        if returns[True] != returns[False]:
            raise SystemExit(f"{world}: the two paths learned different episodes")
        row = {}
        for shortcuts, label in ((False, "before"), (True, "shortcuts")):
            plan = statistics.median(p for p, _ in times[shortcuts])
            total = statistics.median(t for _, t in times[shortcuts])
            row[label] = (plan / steps * 1e6, total / steps * 1e6)
        out[world] = row
        before, now = row["before"], row["shortcuts"]
        print(
            f"{world}: planning {before[0]:,.1f} -> {now[0]:,.1f} us per step ({before[0] / now[0]:.1f}x); "
            f"training {before[1]:,.1f} -> {now[1]:,.1f} us per step ({before[1] / now[1]:.1f}x); "
            f"same {len(returns[True])} episodes"
        )
    machine = platform.processor() or platform.machine()
    print(f"median of {repeat} interleaved runs each; {machine}, Python {platform.python_version()}")
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    main(parser.parse_args().repeat)
