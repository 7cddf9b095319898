"""What evaluation costs in the taxi commands, and an exact evaluation's two horizon paths side by side.

    python benchmarks/bench_evaluation.py [--steps 60000] [--rounds 5]

1. The evaluation share: ``hrlkit run hierarchies/taxi5x5.yaml`` (MAXQ-Q) and the same file with
   ``defaults.learner=mb_maxq``, each trained for ``--steps`` steps with its exact evaluation every
   1,000 steps (the file's schedule); the time inside the evaluations over the time of the whole
   training loop.
2. One exact evaluation of the trained MAXQ-Q policy (the 300 starts, every (state, call stack) the
   greedy policy reaches), with the horizon recursion as gathers (one next configuration each, the
   deterministic taxi) and as the sparse products the stochastic case needs, interleaved over
   ``--rounds`` rounds of 10 evaluations; the two give the same numbers bit for bit (checked here).
"""

from __future__ import annotations

import argparse
import functools
import json
import platform
import time

import numpy as np

import hrlkit.exact as exact
import hrlkit.training as training
from hrlkit.loader import load_hierarchy

FILE = "taxi5x5"


def share(overrides: list[str], steps: int) -> tuple[float, float, int]:
    """(evaluation share, seconds per evaluation, evaluations) of one training run."""
    spent = [0.0, 0]
    inner = training.evaluate_exactly

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t0
            spent[1] += 1

    training.evaluate_exactly = timed
    try:
        h = load_hierarchy(FILE, overrides=[f"training.steps={steps}", *overrides])
        t0 = time.perf_counter()
        training.Trainer(h).train()
        total = time.perf_counter() - t0
    finally:
        training.evaluate_exactly = inner
    return spent[0] / total, spent[0] / max(spent[1], 1), int(spent[1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=60_000)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    out: dict = {"evaluation share": {}}
    for label, overrides in (("MAXQ-Q", []), ("MB-MAXQ", ["defaults.learner=mb_maxq"])):
        frac, per, n = share(overrides, args.steps)
        out["evaluation share"][label] = {"share": round(frac, 3), "ms per evaluation": round(per * 1e3, 2), "n": n}

    h = load_hierarchy(FILE, overrides=[f"training.steps={args.steps}", "training.eval_every_steps=0"])
    trainer = training.Trainer(h)
    trainer.train()
    model, settings = h.simulator.model(), trainer.settings
    horizon = settings.get("eval_max_steps") or settings.get("max_steps_per_episode") or h.simulator.max_steps
    paths = {"gathers": exact.horizon_moments, "sparse": functools.partial(exact.horizon_moments, sparse_only=True)}
    inner = exact.horizon_moments
    times: dict[str, list[float]] = {k: [] for k in paths}
    results = {}
    try:
        for r in range(args.rounds):
            for name in list(paths)[r % 2 :] + list(paths)[: r % 2]:
                exact.horizon_moments = paths[name]
                t0 = time.perf_counter()
                for _ in range(10):
                    h.epoch += 1  # a new epoch: nothing kept from the last evaluation
                    results[name] = exact.evaluate_exactly(h, model, horizon)
                times[name].append((time.perf_counter() - t0) / 10 * 1e3)
    finally:
        exact.horizon_moments = inner
    same = all(results["gathers"][k] == results["sparse"][k] for k in ("mean_return", "std_return", "mean_steps"))
    if not same:
        raise SystemExit("the two horizon paths gave different numbers")
    med = {k: round(float(np.median(v)), 2) for k, v in times.items()}
    out["one exact evaluation, ms"] = med
    out["sparse / gathers"] = round(med["sparse"] / med["gathers"], 2)
    out["configurations"] = results["gathers"]["configurations"]
    out["mean_return"] = results["gathers"]["mean_return"]
    out["machine"] = f"{platform.machine()}, Python {platform.python_version()}"
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
