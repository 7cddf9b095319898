"""Cost of one V_Nav decision at N = 1342 (thesis §3.2.2), beside refitting the GP every time.

    python benchmarks/bench_vnav.py

The Navigate learner of hierarchies/vancouver.yaml is given data at every
(C, T) pair of the map (61 intersections x 22 targets) except the ones a
decision at intersection C needs: its adjacent intersections for target T.
Then, in one run:

1. one decision: ``choose`` with active exploration (EI) at C, i.e. the GP
   mean and variance at the adjacent points with the cached Cholesky factor
   (O(N^2)); goal < 2 ms;
2. one learning write: the value at one point changed and re-solved
   (``set_targets``, O(N^2)) plus the decision after it; and a write alone
   at the first, the middle and the last row of D (the re-solve starts at
   the block of the first changed row);
3. the same decision when the GP is refitted from scratch first (O(N^3)
   Cholesky of the 1342 x 1342 kernel matrix), what a V_Nav without the
   cached factor would pay per decision;

and prints the ratio of (3) to (1) and (2).
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

import numpy as np
from _timing import median_time

from hrlkit.loader import load_hierarchy

ROOT = Path(__file__).resolve().parents[1]


def main(repeat: int = 30) -> dict:
    h = load_hierarchy(ROOT / "hierarchies" / "vancouver.yaml")
    sim, nav_node = h.simulator, h.nodes["Navigate"]
    nav = nav_node.learner
    targets = sim.navigation_targets()
    c, t = 43, targets[0]
    adjacent = sim.adjacent(c)
    rng = np.random.default_rng(0)
    # Values that look like real ones: about -0.75 per 0.3 s at 60 km/h, plus noise.
    for cc in range(1, sim.n_nodes + 1):
        for tt in targets:
            if cc != tt and not (tt == t and cc in adjacent):
                dist = np.hypot(*(sim.xy[cc] - sim.xy[tt]))
                nav._write(cc, tt, -0.75 * dist / (16.67 * 0.3) * (1.0 + 0.1 * rng.random()))
    nav.flush()
    n = nav.gp.n
    s = sim.reset(rng, start=(c, 1, 2))
    actions = nav_node.child_actions(s, (t,))
    nav.task_started(s, (t,), False)

    def decide():
        nav.seen = {}
        return nav.choose(s, (t,), actions, rng, False)

    decide()
    decision = median_time(decide, repeat)

    row = nav.index[(c, t)]
    values = nav.gp.y.copy()

    def write_and_decide():
        nav.gp.set_targets(np.array([values[row] * 0.999]), np.array([row]))
        decide()

    write = median_time(write_and_decide, repeat)

    # A write re-solves L^{-1} y from the block holding its row on: a late row costs less than an early one.
    writes = {}
    for name, at in (("first", 0), ("middle", n // 2), ("last", n - 1)):
        value = values[at]
        writes[name] = median_time(lambda at=at, value=value: nav.gp.set_targets([value], [at]), repeat)

    X, y = nav.gp.X.copy(), nav.gp.y.copy()

    def refit_and_decide():
        nav.gp.fit(X, y, capacity=nav.capacity)
        decide()

    refit = median_time(refit_and_decide, max(3, repeat // 5))
    out = {
        "N": n,
        "adjacent_points": len(adjacent),
        "decision_ms": round(1e3 * decision, 3),
        "write_and_decision_ms": round(1e3 * write, 3),
        "refit_and_decision_ms": round(1e3 * refit, 3),
        "write at the first row_ms": round(1e3 * writes["first"], 3),
        "write at the middle row_ms": round(1e3 * writes["middle"], 3),
        "write at the last row_ms": round(1e3 * writes["last"], 3),
        "refit / decision": round(refit / decision, 1),
        "refit / (write + decision)": round(refit / write, 1),
        "goal_decision_under_2ms": decision < 2e-3,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}",
        "python": sys.version.split()[0],
        "numpy": np.__version__,
    }
    return out


if __name__ == "__main__":
    for key, value in main().items():
        print(f"{key:28s} {value}")
