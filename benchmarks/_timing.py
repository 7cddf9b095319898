"""The timing helper the benchmarks share (``python benchmarks/bench_*.py`` puts this folder on sys.path)."""

from __future__ import annotations

import time

import numpy as np


def median_time(fn, repeat: int) -> float:
    """The median of ``repeat`` timings of fn() in seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))
