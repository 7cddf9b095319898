"""The expression language: one generated function per expression beside the tree of closures (issue 16, item 2).

    python benchmarks/bench_expr.py

Times a call of the 5x5 taxi's derived feature ``taxi_at`` (an if_else
chain over the taxi's row and column) and of a termination of each form,
interleaved, the best of five repeats of 200,000 calls, and prints the
ratio. ``hrlkit.expr.GENERATE = False`` gives the closures (the interpreter
the generated functions are tested against, tests/test_expr_codegen.py).
"""

from __future__ import annotations

import platform
import timeit

import yaml

import hrlkit
from hrlkit import expr

NAMES = {n: expr.Slot("state", i, "num") for i, n in enumerate(["taxi_row", "taxi_col", "passenger", "destination"])}
NAMES["taxi_at"] = expr.Slot("state", 4, "num")


def main(calls: int = 200_000, repeat: int = 5) -> dict:
    doc = yaml.safe_load((hrlkit.SHIPPED / "taxi5x5.yaml").read_text())
    cases = {"taxi_at": doc["derived"]["taxi_at"], "Get's termination": doc["tasks"]["Get"]["termination"]}
    state = (2, 3, 1, 0, 4)
    out = {}
    for name, text in cases.items():
        best = {}
        for _ in range(repeat):
            for generate in (False, True):
                expr.GENERATE = generate
                fn, _ = expr.compile_expr(text, NAMES)
                t = timeit.timeit(lambda fn=fn: fn(state, ()), number=calls) / calls * 1e9
                best[generate] = min(best.get(generate, t), t)
        expr.GENERATE = True
        out[name] = (best[False], best[True])
        print(f"{name}: closures {best[False]:.0f} ns, generated {best[True]:.0f} ns ({best[False] / best[True]:.1f}x)")
    print(f"best of {repeat} x {calls:,} calls each; {platform.machine()}, Python {platform.python_version()}")
    return out


if __name__ == "__main__":
    main()
