"""Executor throughput on the 5x5 Taxi, as ratios against a bare loop in the same run.

    python benchmarks/bench_executor.py [--steps 100000]

The bare loop is hand-written flat Q-learning over the same simulator object
(same α, γ, ε, the same dict-of-tuples table and the same numpy generator);
the hierarchy's overhead is (bare steps/s) / (executor steps/s). No
evaluation runs in any of the timed loops.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from hrlkit.executor import Executor
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.taxi.taxi import Taxi

HIER = Path(__file__).resolve().parents[1] / "hierarchies"


def bare_q(steps: int, seed: int = 0) -> float:
    """Flat Q-learning written straight against the simulator; returns steps per second."""
    sim, rng = Taxi(), np.random.default_rng(seed)
    Q: dict = {}
    alpha, gamma, eps, n_actions = 0.1, 0.99, 0.1, 6
    done_steps = 0
    t0 = time.perf_counter()
    while done_steps < steps:
        s = sim.reset(rng)
        for _ in range(sim.max_steps):
            qs = [Q.get((s, a), 0.0) for a in range(n_actions)]
            if rng.random() < eps:
                a = int(rng.integers(n_actions))
            else:
                best = max(qs)
                ties = [i for i, q in enumerate(qs) if q == best]
                a = ties[int(rng.integers(len(ties)))] if len(ties) > 1 else ties[0]
            s2, r, done, _ = sim.step(a)
            target = r if done else r + gamma * max(Q.get((s2, b), 0.0) for b in range(n_actions))
            Q[(s, a)] = (1 - alpha) * Q.get((s, a), 0.0) + alpha * target
            s = s2
            done_steps += 1
            if done:
                break
    return done_steps / (time.perf_counter() - t0)


def executor_rate(file: str, steps: int, seed: int = 0) -> float:
    h = load_hierarchy(HIER / file)
    ex, rng = Executor(h), np.random.default_rng(seed)
    done_steps = 0
    t0 = time.perf_counter()
    while done_steps < steps:
        done_steps += ex.run_episode(rng).steps
    return done_steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=100_000)
    args = ap.parse_args()
    bare = bare_q(args.steps)
    flat = executor_rate("taxi5x5_flat.yaml", args.steps)
    maxq = executor_rate("taxi5x5.yaml", args.steps)
    out = {
        "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}",
        "steps": args.steps,
        "bare_flat_q_steps_per_s": round(bare),
        "executor_flat_q_steps_per_s": round(flat),
        "executor_maxq_q_steps_per_s": round(maxq),
        "overhead_flat_q": round(bare / flat, 2),
        "overhead_maxq_q": round(bare / maxq, 2),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
