"""Standard test functions for judging an optimiser on its own (to be minimised).

Each is a ``TestFunction`` with its domain (a d x 2 array of bounds), the known
minimum value and one minimiser. ``f(x)`` accepts one point (d,) or a batch (n, d).
Definitions follow Surjanovic & Bingham's Virtual Library of Simulation Experiments.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class TestFunction:
    """A function to minimise with its domain and known optimum."""

    __test__ = False  # not a pytest test class despite its name
    name: str
    fn: Callable[[np.ndarray], np.ndarray]
    bounds: np.ndarray  # (d, 2): lower, upper per dimension
    f_min: float  # the known global minimum value
    x_min: np.ndarray  # one global minimiser

    @property
    def dim(self) -> int:
        return len(self.bounds)

    def __call__(self, x: ArrayLike) -> float | np.ndarray:
        x = np.asarray(x, dtype=float)
        out = self.fn(np.atleast_2d(x))
        return float(out[0]) if x.ndim == 1 else out


def branin(X: np.ndarray) -> np.ndarray:
    x1, x2 = X[:, 0], X[:, 1]
    b, c, t = 5.1 / (4 * np.pi**2), 5 / np.pi, 1 / (8 * np.pi)
    return (x2 - b * x1**2 + c * x1 - 6) ** 2 + 10 * (1 - t) * np.cos(x1) + 10


_H6_A = np.array(
    [[10, 3, 17, 3.5, 1.7, 8], [0.05, 10, 17, 0.1, 8, 14], [3, 3.5, 1.7, 10, 17, 8], [17, 8, 0.05, 10, 0.1, 14]]
)
_H6_P = 1e-4 * np.array(
    [
        [1312, 1696, 5569, 124, 8283, 5886],
        [2329, 4135, 8307, 3736, 1004, 9991],
        [2348, 1451, 3522, 2883, 3047, 6650],
        [4047, 8828, 8732, 5743, 1091, 381],
    ]
)
_H6_ALPHA = np.array([1.0, 1.2, 3.0, 3.2])


def hartmann6(X: np.ndarray) -> np.ndarray:
    inner = np.einsum("kj,nkj->nk", _H6_A, (X[:, None, :] - _H6_P[None]) ** 2)
    return -np.exp(-inner) @ _H6_ALPHA


def sphere(X: np.ndarray) -> np.ndarray:
    return np.sum(X**2, axis=1)


def levy(X: np.ndarray) -> np.ndarray:
    w = 1 + (X - 1) / 4
    head = np.sin(np.pi * w[:, 0]) ** 2
    body = np.sum((w[:, :-1] - 1) ** 2 * (1 + 10 * np.sin(np.pi * w[:, :-1] + 1) ** 2), axis=1)
    tail = (w[:, -1] - 1) ** 2 * (1 + np.sin(2 * np.pi * w[:, -1]) ** 2)
    return head + body + tail


def ackley(X: np.ndarray, a: float = 20.0, b: float = 0.2, c: float = 2 * np.pi) -> np.ndarray:
    d = X.shape[1]
    return -a * np.exp(-b * np.sqrt(np.sum(X**2, axis=1) / d)) - np.exp(np.sum(np.cos(c * X), axis=1) / d) + a + np.e


def _box(lo: float, hi: float, d: int) -> np.ndarray:
    return np.tile([lo, hi], (d, 1)).astype(float)


def get(name: str, dim: int = 15) -> TestFunction:
    """A test function by name: branin, hartmann6, sphere, levy, ackley (the last three d-dimensional)."""
    if name == "branin":
        return TestFunction(
            "branin", branin, np.array([[-5.0, 10.0], [0.0, 15.0]]), 0.397887357729738, np.array([np.pi, 2.275])
        )
    if name == "hartmann6":
        x = np.array([0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573])
        return TestFunction("hartmann6", hartmann6, _box(0, 1, 6), -3.32236801141551, x)
    if name == "sphere":
        return TestFunction(f"sphere{dim}", sphere, _box(-5.12, 5.12, dim), 0.0, np.zeros(dim))
    if name == "levy":
        return TestFunction(f"levy{dim}", levy, _box(-10, 10, dim), 0.0, np.ones(dim))
    if name == "ackley":
        return TestFunction(f"ackley{dim}", ackley, _box(-32.768, 32.768, dim), 0.0, np.zeros(dim))
    raise ValueError(f"unknown test function {name!r}; choose branin, hartmann6, sphere, levy or ackley")


NAMES = ("branin", "hartmann6", "sphere", "levy", "ackley")
