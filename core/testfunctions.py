"""Standard test functions for judging an optimiser on its own (to be minimised).

Each is a ``TestFunction`` with its domain (a d x 2 array of bounds), the known
minimum value and one minimiser. ``f(x)`` accepts one point (d,) or a batch (n, d).
Definitions follow Surjanovic & Bingham's Virtual Library of Simulation Experiments;
``elliptic`` is the ill-conditioned ellipsoid of the BBOB / CEC suites (condition 1e6).
``shifted`` moves a function's minimiser away from the centre of its box, where
DIRECT (and any centre-first design) would otherwise find it by construction.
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


def rosenbrock(X: np.ndarray) -> np.ndarray:
    """A curved, narrow valley: the classic ill-conditioned test."""
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (X[:, :-1] - 1) ** 2, axis=1)


def rastrigin(X: np.ndarray) -> np.ndarray:
    """A bowl covered with about 10^d regularly spaced local minima."""
    return 10.0 * X.shape[1] + np.sum(X**2 - 10.0 * np.cos(2 * np.pi * X), axis=1)


def griewank(X: np.ndarray) -> np.ndarray:
    """A wide bowl with a product of cosines: many shallow local minima."""
    i = np.arange(1, X.shape[1] + 1)
    return np.sum(X**2, axis=1) / 4000.0 - np.prod(np.cos(X / np.sqrt(i)), axis=1) + 1.0


_SCHWEFEL_C = 418.98288727243374  # max of x sin(sqrt|x|) on [-500, 500], at x = 420.9687...
_SCHWEFEL_X = 420.9687463599821  # root of sin(u) + (u/2) cos(u) = 0 with u = sqrt(x)


def schwefel(X: np.ndarray) -> np.ndarray:
    """Deceptive: the best local minima lie far from each other, the global one near a corner."""
    return _SCHWEFEL_C * X.shape[1] - np.sum(X * np.sin(np.sqrt(np.abs(X))), axis=1)


_ST_X = -2.9035340277711783  # the lower root of 4x^3 - 32x + 5 = 0


def styblinski_tang(X: np.ndarray) -> np.ndarray:
    """Separable; 2^d local minima, the global one at -2.9035 in every coordinate."""
    return 0.5 * np.sum(X**4 - 16 * X**2 + 5 * X, axis=1)


def zakharov(X: np.ndarray) -> np.ndarray:
    """A bowl whose quartic term makes it steep and ill-conditioned along (1, 2, ..., d)."""
    s = X @ (0.5 * np.arange(1, X.shape[1] + 1))
    return np.sum(X**2, axis=1) + s**2 + s**4


def dixon_price(X: np.ndarray) -> np.ndarray:
    """A valley: x_i = 2^(-(2^i - 2) / 2^i) at the minimum."""
    i = np.arange(2, X.shape[1] + 1)
    return (X[:, 0] - 1) ** 2 + np.sum(i * (2 * X[:, 1:] ** 2 - X[:, :-1]) ** 2, axis=1)


def michalewicz(X: np.ndarray, m: float = 10.0) -> np.ndarray:
    """Steep, narrow ridges and valleys (m = 10); d! local minima."""
    i = np.arange(1, X.shape[1] + 1)
    return -np.sum(np.sin(X) * np.sin(i * X**2 / np.pi) ** (2 * m), axis=1)


def rotated_hyper_ellipsoid(X: np.ndarray) -> np.ndarray:
    """sum_i sum_{j <= i} x_j^2: a bowl whose axes are not the coordinate axes."""
    return np.sum(np.cumsum(X**2, axis=1), axis=1)


def elliptic(X: np.ndarray) -> np.ndarray:
    """sum_i 10^(6 (i - 1) / (d - 1)) x_i^2: an ellipsoid of condition number 1e6."""
    w = 10.0 ** (6.0 * np.arange(X.shape[1]) / max(X.shape[1] - 1, 1))
    return X**2 @ w


def powell(X: np.ndarray) -> np.ndarray:
    """Groups of four coordinates; the Hessian is singular at the minimum (d a multiple of 4)."""
    a, b, c, e = X[:, 0::4], X[:, 1::4], X[:, 2::4], X[:, 3::4]
    return np.sum((a + 10 * b) ** 2 + 5 * (c - e) ** 2 + (b - 2 * c) ** 4 + 10 * (a - e) ** 4, axis=1)


def _michalewicz_minimiser(dim: int, m: float = 10.0) -> np.ndarray:
    """The minimiser, coordinate by coordinate (the function is separable): a grid, then finer grids."""
    x = np.empty(dim)
    for k in range(dim):
        grid = np.linspace(0.0, np.pi, 200_001)
        for _ in range(6):
            g = -np.sin(grid) * np.sin((k + 1) * grid**2 / np.pi) ** (2 * m)
            best = grid[int(np.argmin(g))]
            step = (grid[1] - grid[0]) * 2
            grid = np.linspace(max(best - step, 0.0), min(best + step, np.pi), 2001)
        x[k] = best
    return x


def _box(lo: float, hi: float, d: int) -> np.ndarray:
    return np.tile([lo, hi], (d, 1)).astype(float)


def get(name: str, dim: int = 15) -> TestFunction:
    """A test function by name (``NAMES``); all but branin and hartmann6 take ``dim``."""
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
    if name == "rosenbrock":
        return TestFunction(f"rosenbrock{dim}", rosenbrock, _box(-5, 10, dim), 0.0, np.ones(dim))
    if name == "rastrigin":
        return TestFunction(f"rastrigin{dim}", rastrigin, _box(-5.12, 5.12, dim), 0.0, np.zeros(dim))
    if name == "griewank":
        return TestFunction(f"griewank{dim}", griewank, _box(-600, 600, dim), 0.0, np.zeros(dim))
    if name == "schwefel":
        return TestFunction(f"schwefel{dim}", schwefel, _box(-500, 500, dim), 0.0, np.full(dim, _SCHWEFEL_X))
    if name == "styblinski_tang":
        f_min = float(styblinski_tang(np.full((1, dim), _ST_X))[0])  # -39.16616570377141 * dim
        return TestFunction(f"styblinski_tang{dim}", styblinski_tang, _box(-5, 5, dim), f_min, np.full(dim, _ST_X))
    if name == "zakharov":
        return TestFunction(f"zakharov{dim}", zakharov, _box(-5, 10, dim), 0.0, np.zeros(dim))
    if name == "dixon_price":
        i = np.arange(1, dim + 1)
        x = 2.0 ** (-(2.0**i - 2) / 2.0**i)
        return TestFunction(f"dixon_price{dim}", dixon_price, _box(-10, 10, dim), 0.0, x)
    if name == "michalewicz":
        x = _michalewicz_minimiser(dim)
        return TestFunction(f"michalewicz{dim}", michalewicz, _box(0, np.pi, dim), float(michalewicz(x[None])[0]), x)
    if name == "rotated_hyper_ellipsoid":
        return TestFunction(
            f"rotated_hyper_ellipsoid{dim}", rotated_hyper_ellipsoid, _box(-65.536, 65.536, dim), 0.0, np.zeros(dim)
        )
    if name == "elliptic":
        return TestFunction(f"elliptic{dim}", elliptic, _box(-5, 5, dim), 0.0, np.zeros(dim))
    if name == "powell":
        if dim % 4:
            raise ValueError(f"powell needs a dimension that is a multiple of 4, got {dim}")
        return TestFunction(f"powell{dim}", powell, _box(-4, 5, dim), 0.0, np.zeros(dim))
    raise ValueError(f"unknown test function {name!r}; choose {', '.join(NAMES)}")


def shifted(tf: TestFunction, fraction: float = 0.4, seed: int = 0) -> TestFunction:
    """``tf`` with its minimiser moved by a fixed random offset of up to ``fraction`` of the half-width.

    f_s(x) = f(x - delta): the domain and the minimum value stay, the minimiser is
    x_min + delta, so it is no longer where a centre-first search looks first.
    The offset is drawn from ``seed``; the minimiser must stay inside the box.
    """
    lo, hi = tf.bounds[:, 0], tf.bounds[:, 1]
    delta = np.random.default_rng(seed).uniform(-fraction, fraction, tf.dim) * (hi - lo) / 2
    x_min = tf.x_min + delta
    if np.any(x_min < lo) or np.any(x_min > hi):
        raise ValueError(f"a shift of {fraction} of the half-width moves {tf.name}'s minimiser out of its box")
    fn = tf.fn
    return TestFunction(f"{tf.name}s", lambda X: fn(X - delta), tf.bounds, tf.f_min, x_min)


NAMES = (
    "branin",
    "hartmann6",
    "sphere",
    "levy",
    "ackley",
    "rosenbrock",
    "rastrigin",
    "griewank",
    "schwefel",
    "styblinski_tang",
    "zakharov",
    "dixon_price",
    "michalewicz",
    "rotated_hyper_ellipsoid",
    "elliptic",
    "powell",
)
