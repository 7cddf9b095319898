"""Gaussian-process regression for Bayesian active learning (thesis §3.2, eq. 3.10).

    mu(x)      = m(x) + k^T K^{-1} (V - m(X))                        (3.10)
    sigma^2(x) = k(x, x) - k^T K^{-1} k   [+ GLS term for a learned mean]

Numbers are float64. Targets are standardised, ``V_s = (V - c) / s`` with ``c``
the sample mean and ``s`` the standard deviation of the targets; everything
below works in those units and ``predict`` maps back. ``K = sf2 * R + noise * I``
where ``R`` is a correlation kernel (amplitude 1) on length-scaled inputs.

Factorisation: ``K = L L^T`` (``scipy.linalg.cholesky(lower=True)``), retried
with a jitter that grows x10 when LAPACK refuses the matrix. ``L`` lives in a
buffer with spare capacity so that ``add`` appends a row in O(N^2) and the
triangular solves run block-wise on the buffer without copying it. Nothing that
is kept depends on ``c`` or ``s`` except through ``L^{-1} 1`` and ``L^{-1} u``
(``u`` the targets on a reference scale fixed at ``fit``), so re-standardising
after an append or a change of targets is O(N^2) and exact; ``K`` never depends
on the targets, so ``set_targets`` never refactors.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import LinAlgError, cholesky, solve_triangular
from scipy.spatial.distance import cdist

KERNELS = ("se", "matern32", "matern52")
MEANS = ("zero", "constant", "learned")
BASES = ("constant", "linear", "quadratic", "pair_distance")
VAR_FLOOR = 1e-12  # posterior variance floor, standardised units
_BLOCK = 256  # block size of the buffered triangular solves
_SQ3, _SQ5 = np.sqrt(3.0), np.sqrt(5.0)


def correlation(kind: str, r2: np.ndarray) -> np.ndarray:
    """Kernel value (amplitude 1) from the squared length-scaled distance r2."""
    if kind == "se":
        return np.exp(-0.5 * r2)
    r = np.sqrt(r2)
    if kind == "matern32":
        return (1.0 + _SQ3 * r) * np.exp(-_SQ3 * r)
    if kind == "matern52":
        return (1.0 + _SQ5 * r + (5.0 / 3.0) * r2) * np.exp(-_SQ5 * r)
    raise ValueError(f"unknown kernel {kind!r}; choose one of {', '.join(KERNELS)}")


def _dcorr_dr2(kind: str, r2: np.ndarray) -> np.ndarray:
    """-2 dR/d(r2): multiplied by (x_d - x'_d)^2 / l_d^2 it gives dR/d(log l_d)."""
    if kind == "se":
        return np.exp(-0.5 * r2)
    r = np.sqrt(r2)
    if kind == "matern32":
        return 3.0 * np.exp(-_SQ3 * r)
    return (5.0 / 3.0) * (1.0 + _SQ5 * r) * np.exp(-_SQ5 * r)


def kernel_matrix(kind: str, A: np.ndarray, B: np.ndarray, lengthscale: ArrayLike) -> np.ndarray:
    """R(A, B): correlations between the rows of A and B (one length per dim or one for all)."""
    ls = np.asarray(lengthscale, dtype=float)
    return correlation(kind, cdist(A / ls, B / ls, "sqeuclidean"))


def basis(kind: str, X: np.ndarray) -> np.ndarray:
    """Regressors h(x) of the learned (GLS) mean: 1 | 1, x | 1, x, x^2 (per dimension) | 1, |a - b|.

    ``pair_distance``: x holds two points of the same space, a (the first half) and b (the second);
    the regressor is their Euclidean distance (V_Nav's (x_C, y_C, x_T, y_T): the way still to go)."""
    cols = [np.ones((len(X), 1))]
    if kind in ("linear", "quadratic"):
        cols.append(X)
    if kind == "quadratic":
        cols.append(X * X)
    if kind == "pair_distance":
        half = X.shape[1] // 2
        cols.append(np.sqrt(np.sum((X[:, :half] - X[:, half : 2 * half]) ** 2, axis=1))[:, None])
    if kind not in BASES:
        raise ValueError(f"unknown basis {kind!r}; choose one of {', '.join(BASES)}")
    return np.hstack(cols)


def _solve_lower(
    Lb: np.ndarray, n: int, b: np.ndarray, trans: bool = False, known: np.ndarray | None = None, first: int = 0
) -> np.ndarray:
    """Solve L x = b (or L^T x = b) with L = Lb[:n, :n], block by block, without copying Lb.

    ``known``/``first`` (forward solves only): ``known`` is the solution for a right-hand side that
    differs from ``b`` only in rows ``first`` and later; the blocks before the one holding row
    ``first`` are taken from it, and the rest solved exactly as a whole solve would: the same result
    bit for bit, at the cost of the rows from that block on.
    """
    if Lb.shape[0] == n:
        return solve_triangular(Lb, b, lower=True, trans=int(trans), check_finite=False)
    x = np.array(b, dtype=float)
    starts = list(range(0, n, _BLOCK))
    if known is not None and not trans:
        skip = first // _BLOCK
        x[: skip * _BLOCK] = known[: skip * _BLOCK]
        starts = starts[skip:]
    for s in reversed(starts) if trans else starts:
        e = min(s + _BLOCK, n)
        if trans and e < n:
            x[s:e] -= Lb[e:n, s:e].T @ x[e:n]
        elif not trans and s:
            x[s:e] -= Lb[s:e, :s] @ x[:s]
        x[s:e] = solve_triangular(Lb[s:e, s:e], x[s:e], lower=True, trans=int(trans), check_finite=False)
    return x


class GaussianProcess:
    """GP regression with fixed hyperparameters, a Cholesky factor and O(N^2) appends.

    kernel: "se" (Gaussian), "matern32" or "matern52". lengthscale: a float
    (isotropic, the thesis's kernel width k) or one value per input dimension.
    mean: "zero" (prior mean 0 in the caller's units, eq. 3.10 as printed),
    "constant" (``mean_value``, or the sample mean when None) or "learned"
    (generalised least squares on ``basis`` regressors, with its extra
    variance term). signal_var and noise are in standardised units; noise is
    the nugget on the diagonal, raised by ``jitter`` when Cholesky fails.
    """

    # Solves and factors of the current data: arrays once fitted, None until then (or while stale).
    _Linv: Any = None
    _alpha: Any = None
    _zH: Any = None

    def __init__(
        self,
        kernel: str = "matern52",
        lengthscale: ArrayLike = 0.5,
        mean: str = "constant",
        basis: str = "constant",
        signal_var: float = 1.0,
        noise: float = 1e-8,
        standardise: bool = True,
        mean_value: float | None = None,
        max_jitter: float = 1.0,
    ) -> None:
        if kernel not in KERNELS:
            raise ValueError(f"unknown kernel {kernel!r}; choose one of {', '.join(KERNELS)}")
        if mean not in MEANS:
            raise ValueError(f"unknown mean {mean!r}; choose one of {', '.join(MEANS)}")
        if basis not in BASES:
            raise ValueError(f"unknown basis {basis!r}; choose one of {', '.join(BASES)}")
        self.kernel, self.mean, self.basis = kernel, mean, basis
        self.lengthscale = np.asarray(lengthscale, dtype=float)
        self.signal_var, self.noise, self.jitter = float(signal_var), float(noise), 0.0
        self.standardise, self.mean_value, self.max_jitter = standardise, mean_value, max_jitter
        self.n = 0

    # ---- data and factorisation -------------------------------------------------
    def fit(self, X: ArrayLike, y: ArrayLike, capacity: int | None = None) -> GaussianProcess:
        """Take the data (N x d inputs, N targets) and factor K: O(N^3)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        y = np.asarray(y, dtype=float).ravel()
        if len(X) != len(y) or len(y) == 0:
            raise ValueError(f"fit needs as many targets as inputs (got {len(X)} and {len(y)})")
        n, cap = len(y), max(len(y), capacity or 0)
        self._X, self._y = np.empty((cap, X.shape[1])), np.empty(cap)
        self._X[:n], self._y[:n], self.n = X, y, n
        self._ref, self._sref = float(np.mean(y)), float(np.std(y)) or 1.0
        self.jitter = 0.0
        self._refactor(capacity=cap)
        return self

    def set_lengthscale(self, lengthscale: ArrayLike) -> GaussianProcess:
        """Change the kernel width: all of K changes, so refactor (O(N^3))."""
        self.lengthscale = np.asarray(lengthscale, dtype=float)
        if self.n:
            self.jitter = 0.0
            self._refactor()
        return self

    def _refactor(self, capacity: int | None = None) -> None:
        n, X = self.n, self._X[: self.n]
        K = self.signal_var * kernel_matrix(self.kernel, X, X, self.lengthscale)
        jitter = self.jitter
        while True:
            Kj = K.copy()
            Kj[np.diag_indices(n)] += self.noise + jitter
            try:
                L = cholesky(Kj, lower=True, check_finite=False)
                break
            except LinAlgError:
                jitter = 1e-10 * self.signal_var if jitter == 0 else 10.0 * jitter
                if jitter > self.max_jitter * self.signal_var:
                    raise LinAlgError(f"kernel matrix not positive definite even with jitter {jitter:.1e}") from None
        self.jitter = jitter
        self._Linv = None
        cap = max(capacity or 0, self._X.shape[0])
        self._L = np.zeros((cap, cap)) if cap > n else L
        if cap > n:
            self._L[:n, :n] = L
        self._z1 = _solve_lower(self._L, n, np.ones(n))
        self._zu = _solve_lower(self._L, n, (self._y[:n] - self._ref) / self._sref)
        self._zH = _solve_lower(self._L, n, basis(self.basis, X)) if self.mean == "learned" else None
        self._restandardise()

    def add(self, x: ArrayLike, y: float) -> GaussianProcess:
        """Append one observation with fixed hyperparameters: O(N^2) Cholesky row append."""
        x = np.asarray(x, dtype=float).ravel()
        if self.n == 0:
            return self.fit(x[None, :], [y])
        n = self.n
        if n == self._X.shape[0]:
            self._grow(2 * n)
        k = self.signal_var * kernel_matrix(self.kernel, self._X[:n], x[None, :], self.lengthscale)[:, 0]
        l = _solve_lower(self._L, n, k)  # noqa: E741  (the new row of L, as in the equations)
        d2 = self.signal_var + self.noise + self.jitter - l @ l
        self._X[n], self._y[n] = x, y
        self.n = n + 1
        if not (d2 > 0.0 and np.isfinite(d2)):  # near-duplicate under this jitter: escalate and refactor
            self.jitter = max(10.0 * self.jitter, 1e-10 * self.signal_var)
            self._refactor()
            return self
        d = np.sqrt(d2)
        self._Linv = None
        self._L[n, :n], self._L[n, n] = l, d
        self._z1 = np.append(self._z1, (1.0 - l @ self._z1) / d)
        self._zu = np.append(self._zu, ((y - self._ref) / self._sref - l @ self._zu) / d)
        if self._zH is not None:
            h = basis(self.basis, x[None, :])[0]
            self._zH = np.vstack([self._zH, (h - l @ self._zH) / d])
        self._restandardise()
        return self

    def _grow(self, cap: int) -> None:
        n = self.n
        L, X, y = self._L, self._X, self._y
        self._L, self._X, self._y = np.zeros((cap, cap)), np.empty((cap, X.shape[1])), np.empty(cap)
        self._L[:n, :n], self._X[:n], self._y[:n] = L[:n, :n], X[:n], y[:n]

    def set_targets(self, y: ArrayLike, index: ArrayLike | None = None) -> GaussianProcess:
        """Replace all targets, or those at ``index``, in place: O(N^2), K is untouched."""
        if index is None:
            y = np.asarray(y, dtype=float).ravel()
            if len(y) != self.n:
                raise ValueError(f"set_targets needs {self.n} targets, got {len(y)}")
            self._y[: self.n] = y
            first = 0
        else:
            index = np.atleast_1d(np.asarray(index))
            self._y[index] = y
            first = int(index.min()) if len(index) and index.min() >= 0 else 0
        # Only the rows from the first changed target on can change in L^{-1} y.
        u = (self._y[: self.n] - self._ref) / self._sref
        self._zu = _solve_lower(self._L, self.n, u, known=self._zu, first=first)
        self._restandardise()
        return self

    def _restandardise(self) -> None:
        """Centre/scale of the targets and the solves that depend on them: O(N^2) at most."""
        y = self._y[: self.n]
        self.center = float(np.mean(y)) if self.standardise else 0.0
        self.scale = (float(np.std(y)) or 1.0) if self.standardise and self.n > 1 else 1.0
        r = self._sref / self.scale
        zs = r * self._zu - ((self.center - self._ref) / self.scale) * self._z1  # L^{-1} V_s
        if self.mean == "learned":
            A = self._zH.T @ self._zH
            self._Ainv = np.linalg.pinv(A)
            self.beta = self._Ainv @ (self._zH.T @ zs)
            self._w = zs - self._zH @ self.beta
        else:
            self._w = zs - self._prior_mean_std() * self._z1
        self._alpha = None

    def _prior_mean_std(self) -> float:
        """Prior mean (constant) on the standardised scale."""
        raw = 0.0 if self.mean == "zero" else (self.center if self.mean_value is None else self.mean_value)
        return (raw - self.center) / self.scale

    # ---- posterior --------------------------------------------------------------
    @property
    def X(self) -> np.ndarray:
        return self._X[: self.n]

    @property
    def y(self) -> np.ndarray:
        return self._y[: self.n]

    def predict(self, Xq: ArrayLike, return_var: bool = True, standardised: bool = False) -> Any:
        """Posterior mean and variance at the rows of Xq (eq. 3.10); variance floored at 1e-12 s^2."""
        Xq = np.atleast_2d(np.asarray(Xq, dtype=float))
        Ks = self.signal_var * kernel_matrix(self.kernel, self._X[: self.n], Xq, self.lengthscale)
        H = basis(self.basis, Xq) if self.mean == "learned" else None
        m = H @ self.beta if H is not None else self._prior_mean_std()
        if not return_var:
            if self._alpha is None:
                self._alpha = _solve_lower(self._L, self.n, self._w, trans=True)
            mu = m + Ks.T @ self._alpha
            return mu if standardised else self.center + self.scale * mu
        V = _solve_lower(self._L, self.n, Ks)
        mu = m + V.T @ self._w
        var = self.signal_var - np.einsum("ij,ij->j", V, V)
        if H is not None:  # uncertainty of the GLS coefficients (R&W eq. 2.42)
            U = H.T - self._zH.T @ V
            var += np.einsum("ij,ij->j", U, self._Ainv @ U)
        var = np.maximum(var, VAR_FLOOR)
        if standardised:
            return mu, var
        return self.center + self.scale * mu, self.scale**2 * var

    def predict_one(self, x: ArrayLike, standardised: bool = False) -> tuple[float, float]:
        """Posterior (mean, variance) at one point, for many queries between changes of K.

        Uses an explicit L^{-1}, built (O(N^3)) on the first call after K changed, so
        each query is a matrix-vector product: what an acquisition optimiser needs.
        """
        n = self.n
        if self._Linv is None:
            self._Linv = _solve_lower(self._L, n, np.eye(n))
            self._Xls = self._X[:n] / self.lengthscale
            self._Xls2 = np.einsum("ij,ij->i", self._Xls, self._Xls)
        x = np.asarray(x, dtype=float).ravel()
        xl = x / self.lengthscale
        r2 = np.maximum(self._Xls2 + xl @ xl - 2.0 * (self._Xls @ xl), 0.0)  # expanded: one mat-vec
        k = self.signal_var * correlation(self.kernel, r2)
        v = self._Linv @ k
        var = self.signal_var - v @ v
        if self.mean == "learned":
            h = basis(self.basis, x[None, :])[0]
            u = h - self._zH.T @ v
            mu, var = h @ self.beta + v @ self._w, var + u @ self._Ainv @ u
        else:
            mu = self._prior_mean_std() + v @ self._w
        var = max(var, VAR_FLOOR)
        if standardised:
            return float(mu), float(var)
        return self.center + self.scale * float(mu), self.scale**2 * float(var)

    def log_marginal_likelihood(self) -> float:
        """log p(V_s | X) of the standardised targets under the current hyperparameters."""
        n = self.n
        return float(-0.5 * self._w @ self._w - np.log(np.diag(self._L)[:n]).sum() - 0.5 * n * np.log(2 * np.pi))


def fit_hyperparameters(
    X: ArrayLike,
    y: ArrayLike,
    kernel: str = "matern52",
    mean: str = "constant",
    basis_kind: str = "constant",
    ard: bool = True,
    noise: float = 1e-6,
    prior: tuple[float, float] | None = None,
    x0: ArrayLike | None = None,
    bounds: tuple[float, float] = (1e-2, 1e2),
) -> tuple[np.ndarray | float, float, float]:
    """MAP length-scales by L-BFGS-B on the concentrated log marginal likelihood.

    The signal variance and GLS coefficients are profiled out (DACE / Jones et al.
    1998): sf2 = r^T R^{-1} r / N. ``prior`` = (mu, sd) of a log-normal prior on
    each length-scale, e.g. Hvarfner et al. (2024): (sqrt(2) + log(d)/2, sqrt(3)).
    ``noise`` is the nugget relative to sf2. Returns (lengthscale, sf2, noise * sf2).
    """
    X, y = np.asarray(X, dtype=float), np.asarray(y, dtype=float)
    n, d = X.shape
    ys = (y - y.mean()) / (y.std() or 1.0)
    D2 = (X[:, None, :] - X[None, :, :]) ** 2
    H = basis(basis_kind, X) if mean == "learned" else None
    u = ys if mean != "zero" else y / (y.std() or 1.0)
    m = d if ard else 1

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        ls = np.exp(theta) * np.ones(d)
        r2 = (D2 / ls**2).sum(-1)
        R = correlation(kernel, r2)
        R[np.diag_indices(n)] += noise
        try:
            L = cholesky(R, lower=True, check_finite=False)
        except LinAlgError:
            return 1e10, np.zeros_like(theta)
        z = solve_triangular(L, u, lower=True, check_finite=False)
        if H is not None:
            zH = solve_triangular(L, H, lower=True, check_finite=False)
            z = z - zH @ np.linalg.lstsq(zH, z, rcond=None)[0]
        s2 = max(z @ z / n, 1e-300)
        alpha = solve_triangular(L, z, lower=True, trans=1, check_finite=False)
        Rinv = solve_triangular(
            L, solve_triangular(L, np.eye(n), lower=True, check_finite=False), lower=True, trans=1, check_finite=False
        )
        W = (np.outer(alpha, alpha) / s2 - Rinv) * _dcorr_dr2(kernel, r2)
        g = 0.5 * np.einsum("ij,ijd->d", W, D2) / ls**2
        ll = -0.5 * n * np.log(s2) - np.log(np.diag(L)).sum()
        grad = g if ard else np.array([g.sum()])
        if prior is not None:
            ll -= 0.5 * np.sum((theta - prior[0]) ** 2) / prior[1] ** 2
            grad = grad - (theta - prior[0]) / prior[1] ** 2
        return -ll, -grad

    starts = [np.full(m, prior[0] if prior is not None else np.log(0.5 * np.sqrt(d)))]
    if x0 is not None:
        starts.insert(0, np.log(np.broadcast_to(np.asarray(x0, dtype=float), (d,))[:m]))
    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    best = None
    for t0 in starts:
        from scipy.optimize import minimize  # here: importing scipy.optimize costs ~0.5 s

        res = minimize(
            objective, np.clip(t0, lo, hi), jac=True, method="L-BFGS-B", bounds=[(lo, hi)] * m, options={"maxiter": 200}
        )
        if best is None or res.fun < best.fun:
            best = res
    assert best is not None  # starts is never empty
    ls = np.exp(best.x) * np.ones(d) if ard else float(np.exp(best.x[0]))
    gp = GaussianProcess(kernel, ls, mean, basis_kind, 1.0, noise).fit(X, y)
    sf2 = max(float(gp._w @ gp._w) / n, 1e-12)
    return ls, sf2, noise * sf2


def loo_log_predictive(
    X: ArrayLike,
    y: ArrayLike,
    kernel: str = "matern52",
    lengthscale: ArrayLike = 0.5,
    basis_kind: str = "constant",
    noise: float = 1e-6,
) -> float:
    """Leave-one-out log predictive density per point of a GP with a GLS mean on ``basis_kind``.

    With the regression coefficients re-estimated without each point (universal
    kriging, Dubrule 1983), the LOO residuals and variances are closed-form:
    ``Q = K^-1 - K^-1 H (H^T K^-1 H)^-1 H^T K^-1``, ``e_i = (Q V_s)_i / Q_ii``,
    ``var_i = sf2 / Q_ii`` (R&W eq. 5.12 for a zero mean), with ``sf2`` profiled
    out. Unlike the marginal likelihood of a GLS mean, it compares bases with
    different numbers of regressors fairly: extra regressors pay for themselves
    only if they predict held-out points better. -inf when there are too few
    points (fewer than regressors + 3).
    """
    return loo_log_predictives(X, y, kernel, lengthscale, (basis_kind,), noise)[0]


def loo_log_predictives(
    X: ArrayLike, y: ArrayLike, kernel: str, lengthscale: ArrayLike, basis_kinds: Iterable[str], noise: float = 1e-6
) -> list[float]:
    """:func:`loo_log_predictive` for each of ``basis_kinds``, with the kernel matrix factorised once."""
    X, y = np.asarray(X, dtype=float), np.asarray(y, dtype=float)
    n = len(y)
    Hs = [basis(kind, X) for kind in basis_kinds]
    out = [-np.inf] * len(Hs)
    if all(n < H.shape[1] + 3 for H in Hs):
        return out
    ys = (y - y.mean()) / (y.std() or 1.0)
    K = kernel_matrix(kernel, X, X, lengthscale)
    K[np.diag_indices(n)] += noise
    try:
        L = cholesky(K, lower=True, check_finite=False)
    except LinAlgError:
        return out
    Kinv = solve_triangular(
        L, solve_triangular(L, np.eye(n), lower=True, check_finite=False), lower=True, trans=1, check_finite=False
    )
    for i, H in enumerate(Hs):
        if n < H.shape[1] + 3:
            continue
        KiH = Kinv @ H
        Q = Kinv - KiH @ np.linalg.pinv(H.T @ KiH) @ KiH.T
        q = np.diag(Q)
        if np.any(q <= 0):
            continue
        c = Q @ ys
        s2 = max(float(np.mean(c * c / q)), 1e-300)  # profiled signal variance
        out[i] = float(-0.5 * np.mean(np.log(s2 / q)) - 0.5 * (1.0 + np.log(2 * np.pi)))
    return out
