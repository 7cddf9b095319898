"""Bayesian active policy search (thesis §3.2.1, Algorithm 2) as an ask/tell optimiser.

    1: at iteration N
    2: update the Gaussian posterior and EI over D_{1:N}
    3: choose x_{N+1} = argmax_x EI(x)                    (DIRECT over the unit box)
    4: evaluate V_{N+1} = V(x_{N+1}); halt if a stopping criterion is met
    5: augment the data D_{1:N+1} = {D_{1:N}, (x_{N+1}, V_{N+1})}
    6: N = N + 1, go to 2

The optimiser maximises (a policy's value) and knows nothing of the simulator:
``x = opt.ask(); opt.tell(x, V(x))`` until ``opt.done()``. It works in the unit
box [0, 1]^d and maps points to the caller's box ((-1, 1)^d by default, as the
Follow task's weights). The first ``n_init`` points (3 x dim: 45 for 15
parameters) are a Latin hypercube. The exploration weight eps and the kernel
width are annealed over the guided evaluations. ``state_dict()`` is plain data
(lists, numbers, strings): a run rebuilt with ``from_state_dict`` proposes the
same points as one never interrupted, because every proposal is recomputed
from the data, the schedules and the saved random-number state alone.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtri

# scipy.optimize and scipy.stats are imported where they are used: importing them costs about a
# second, which every command line would otherwise pay when the plugins register.
from .acquisition import expected_improvement, log_ei_scalar, log_expected_improvement, upper_confidence_bound
from .gp import GaussianProcess, fit_hyperparameters, loo_log_predictives

SCHEDULES = ("constant", "linear", "geometric")
TRANSFORMS = ("none", "rank", "log")


def transform_targets(kind: str, y: np.ndarray) -> np.ndarray:
    """Monotone maps of the values the GP is fitted to (the order, hence the best point, is kept).

    ``rank``: the Gaussian copula Phi^-1((rank - 1/2) / N), ties averaged: a
    few catastrophic values (a policy that crashes) no longer squash the rest
    of the data into a flat band after standardisation. ``log``: -log(1 + (max
    - y) / s) with s the median distance to the maximum: keeps magnitudes near
    the top, compresses the long tail of bad values.
    """
    y = np.asarray(y, dtype=float)
    if kind == "none" or len(y) < 2:
        return y
    if kind == "rank":
        from scipy.stats import rankdata

        return ndtri((rankdata(y) - 0.5) / len(y))
    if kind == "log":
        gap = y.max() - y
        s = float(np.median(gap)) or float(gap.max()) or 1.0
        return -np.log1p(gap / s)
    raise ValueError(f"unknown transform {kind!r}; choose {', '.join(TRANSFORMS)}")


def schedule(kind: str, start: float, end: float, progress: float) -> float:
    """A value moved from ``start`` (progress 0) to ``end`` (progress 1)."""
    p = min(max(progress, 0.0), 1.0)
    if kind == "constant":
        return start
    if kind == "linear":
        return start + (end - start) * p
    if kind == "geometric":
        return start * (end / start) ** p
    raise ValueError(f"unknown schedule {kind!r}; choose constant, linear or geometric")


@dataclass
class BOSettings:
    """Settings of active policy search; the defaults are those measured in docs/bayesopt.md."""

    n_init: int | None = None  # Latin-hypercube points before the GP steers; None: n_init_per_dim * dim
    n_init_per_dim: float = 3.0  # the design's size per dimension when n_init is None (rounded, at least 2)
    max_evals: int | None = 85  # stop after this many evaluations (None: no limit)
    time_budget: float | None = None  # stop after this many seconds of wall time, run-long
    target: float | None = None  # stop once the best value reaches this
    kernel: str = "matern52"  # "se" (Gaussian), "matern32" or "matern52"
    mean: str = "constant"  # "zero", "constant", "learned" (GLS on `basis`) or "auto" (see _choose_mean)
    basis: str = "constant"  # regressors of a learned mean: constant, linear, quadratic
    hyperparameters: str = "anneal"  # "anneal": the thesis's isotropic widths; "map": fit them each step
    ard: bool = True  # MAP: one length-scale per dimension (else isotropic)
    width: tuple[float, float] = (0.8, 0.2)  # anneal: kernel width start, end, in units of sqrt(dim)
    width_schedule: str = "linear"
    eps: tuple[float, float] = (1.5, 0.5)  # exploration multiplier start, end (UCB: its beta)
    eps_schedule: str = "linear"
    horizon: int | None = None  # guided steps the schedules span; None: max_evals - n_init
    acquisition: str = "logei"  # "logei", "ei" or "ucb"
    ei_form: str = "jones"  # "jones": eps * sigma * phi(z); "thesis": eq. 3.11 with sigma^2
    noise: float = 1e-6  # nugget, relative to the signal variance
    direct_maxfun: int = 1000  # DIRECT's evaluation budget per proposal (vol_tol = 0)
    polish: int = 5  # L-BFGS-B restarts from DIRECT's and the data's best points
    dup_tol: float = 1e-8  # a proposal this close (unit box, max-norm) to data is rejected
    transform: str = "none"  # targets the GP sees: "none", "rank" (Gaussian copula) or "log"
    # A trust region in the style of TuRBO-1 (Eriksson et al. 2019): EI is maximised only in a
    # cube around the best point; its side (unit box) grows after successes, shrinks after failures.
    trust_region: bool = False
    tr_length: tuple[float, float, float] = (0.8, 0.5**7, 1.6)  # side: start, floor (then reset), cap
    tr_success: int = 3  # consecutive improvements that double the side
    tr_failure: int | None = None  # consecutive non-improvements that halve it; None: max(4, dim)

    def check(self) -> None:
        if self.kernel not in ("se", "matern32", "matern52"):
            raise ValueError(f"kernel {self.kernel!r}: choose se, matern32 or matern52")
        if self.mean not in ("zero", "constant", "learned", "auto"):
            raise ValueError(f"mean {self.mean!r}: choose zero, constant, learned or auto")
        if self.hyperparameters not in ("anneal", "map"):
            raise ValueError(f"hyperparameters {self.hyperparameters!r}: choose anneal or map")
        if self.acquisition not in ("logei", "ei", "ucb"):
            raise ValueError(f"acquisition {self.acquisition!r}: choose logei, ei or ucb")
        if self.transform not in TRANSFORMS:
            raise ValueError(f"transform {self.transform!r}: choose {', '.join(TRANSFORMS)}")
        if self.n_init_per_dim <= 0:
            raise ValueError(f"n_init_per_dim {self.n_init_per_dim}: must be positive")
        lo, floor, cap = self.tr_length
        if not 0 < floor <= lo <= cap:
            raise ValueError(f"tr_length {self.tr_length}: need 0 < floor <= start <= cap")
        for kind in (self.width_schedule, self.eps_schedule):
            if kind not in SCHEDULES:
                raise ValueError(f"schedule {kind!r}: choose constant, linear or geometric")


class ActivePolicySearch:
    """Ask/tell maximiser of an expensive function over a box (Algorithm 2)."""

    def __init__(
        self,
        bounds: ArrayLike | None = None,
        dim: int | None = None,
        settings: BOSettings | None = None,
        seed: int = 0,
        _design: bool = True,
    ) -> None:
        if bounds is None:
            if dim is None:
                raise ValueError("give the box (bounds) or the number of parameters (dim)")
            bounds = [(-1.0, 1.0)] * dim
        b = np.asarray(bounds, dtype=float)
        if b.ndim != 2 or b.shape[1] != 2 or np.any(b[:, 1] <= b[:, 0]):
            raise ValueError("bounds must be a list of (low, high) pairs with low < high")
        self.lower, self.upper = b[:, 0], b[:, 1]
        self.dim = len(b)
        self.settings = settings or BOSettings()
        self.settings.check()
        self.n_init = self.settings.n_init or max(2, round(self.settings.n_init_per_dim * self.dim))
        self.rng = np.random.default_rng(seed)
        self._design = []
        if _design:  # (from_state_dict restores the design instead of drawing it)
            from scipy.stats import qmc

            lhs = qmc.LatinHypercube(self.dim, optimization="random-cd", rng=self.rng)
            self._design = list(lhs.random(self.n_init))
        self._U: list[np.ndarray] = []  # evaluated points (unit box)
        self._y: list[float] = []  # and their values
        self._pending: Any = None  # the point (or the rows of a batch) handed out and not yet told
        self._lengthscale: Any = None  # last MAP length-scales, the next fit's warm start
        self._elapsed0, self._t0 = 0.0, time.monotonic()

    # ---- the loop ---------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """The next point to evaluate, in the caller's box (the same one until told)."""
        if self._pending is None:
            self._pending = self._design.pop(0) if self._design else self._propose()
        if np.ndim(self._pending) == 2:  # a batch is out: hand its rows one by one
            return self._to_box(self._pending[0])
        return self._to_box(self._pending)

    def ask_batch(self) -> np.ndarray:
        """The rest of the initial design at once, shape (k, dim); after it, the next proposal (1, dim).

        For callers that can evaluate many points together (a vectorised
        simulator): tell every row back with ``tell``, in any order, before
        asking again. It gives the same sequence as asking one point at a time.
        """
        if self._pending is not None:
            return self._to_box(np.atleast_2d(self._pending))
        if self._design:
            left = len(self._design) if self.settings.max_evals is None else self.settings.max_evals - self.n_evals
            k = max(1, min(len(self._design), left))  # never more than the evaluation budget
            self._pending = np.array(self._design[:k])
            self._design = self._design[k:]
        else:
            self._pending = self._propose()
        return self._to_box(np.atleast_2d(self._pending))

    def tell(self, x: ArrayLike, value: float) -> None:
        """Record the value of a point (Algorithm 2, line 5)."""
        u = (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)
        if not np.isfinite(value):
            raise ValueError(f"value must be finite, got {value}")
        self._U.append(np.clip(u, 0.0, 1.0))
        self._y.append(float(value))
        if self._pending is not None and np.ndim(self._pending) == 2:
            # Part of a batch: drop the row told (the closest one), keep the rest pending.
            i = int(np.argmin(np.max(np.abs(self._pending - u), axis=1)))
            rest = np.delete(self._pending, i, axis=0)
            self._pending = rest if len(rest) else None
        else:
            self._pending = None

    def done(self) -> bool:
        """Any-time stopping: evaluation budget, time budget or target reached."""
        s = self.settings
        return (
            (s.max_evals is not None and len(self._y) >= s.max_evals)
            or (s.time_budget is not None and self.elapsed >= s.time_budget)
            or (s.target is not None and bool(self._y) and self.best_value >= s.target)
        )

    def run(
        self, fn: Callable[[np.ndarray], float], callback: Callable[[ActivePolicySearch], object] | None = None
    ) -> ActivePolicySearch:
        """Ask, evaluate and tell until done(); ``callback(self)`` after each evaluation."""
        while not self.done():
            x = self.ask()
            self.tell(x, fn(x))
            if callback is not None:
                callback(self)
        return self

    # ---- results ----------------------------------------------------------------
    @property
    def elapsed(self) -> float:
        return self._elapsed0 + time.monotonic() - self._t0

    @property
    def n_evals(self) -> int:
        return len(self._y)

    @property
    def X(self) -> np.ndarray:
        return self._to_box(np.array(self._U).reshape(-1, self.dim))

    @property
    def values(self) -> np.ndarray:
        return np.array(self._y)

    @property
    def best_value(self) -> float:
        return max(self._y)

    @property
    def best_x(self) -> np.ndarray:
        return self._to_box(self._U[int(np.argmax(self._y))])

    def _to_box(self, u: ArrayLike) -> np.ndarray:
        return self.lower + np.asarray(u) * (self.upper - self.lower)

    # ---- one proposal: lines 2-3 --------------------------------------------------
    def _progress(self) -> float:
        s = self.settings
        horizon = s.horizon or ((s.max_evals - self.n_init) if s.max_evals else 100)
        return (len(self._y) - self.n_init) / max(horizon - 1, 1)

    def _model(self) -> GaussianProcess:
        s, U = self.settings, np.array(self._U)
        y = transform_targets(s.transform, np.array(self._y))
        mean = "constant" if s.mean == "auto" else s.mean
        if s.hyperparameters == "map":
            prior = (np.sqrt(2.0) + 0.5 * np.log(self.dim), np.sqrt(3.0))  # Hvarfner et al. 2024
            ls, sf2, noise = fit_hyperparameters(
                U, y, s.kernel, mean, s.basis, s.ard, s.noise, prior=prior, x0=self._lengthscale
            )
            self._lengthscale = np.broadcast_to(ls, (self.dim,)).tolist()
        else:
            ls = schedule(s.width_schedule, *s.width, self._progress()) * np.sqrt(self.dim)
            sf2, noise = 1.0, s.noise
        if s.mean == "auto":
            mean = self._choose_mean(U, y, ls)
        return GaussianProcess(s.kernel, ls, mean, s.basis, sf2, noise).fit(U, y)

    def _choose_mean(self, U: np.ndarray, y: np.ndarray, ls: ArrayLike) -> str:
        """mean="auto": the learned mean on `basis` where it predicts left-out points better than a constant.

        Both are scored by the leave-one-out log predictive density at this step's
        length-scales (``gp.loo_log_predictives``, one factorisation for both), so a
        trend (say quadratic) is used only while the data support it; otherwise the
        default constant mean.
        """
        s = self.settings
        trend, flat = loo_log_predictives(U, y, s.kernel, ls, (s.basis, "constant"), s.noise)
        return "learned" if trend > flat else "constant"

    def _acquisition(
        self, gp: GaussianProcess
    ) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], float]]:
        """The acquisition on the standardised scale: (vectorised over rows, one point)."""
        s = self.settings
        eps = schedule(s.eps_schedule, *s.eps, self._progress())
        best = (float(np.max(gp.y)) - gp.center) / gp.scale  # V_max on the GP's (transformed) scale

        def acq(Uq: np.ndarray) -> np.ndarray:
            mu, var = gp.predict(Uq, standardised=True)
            sigma = np.sqrt(var)
            if s.acquisition == "ucb":
                return upper_confidence_bound(mu, sigma, eps)
            if s.acquisition == "ei":
                return expected_improvement(mu, sigma, best, eps, s.ei_form)
            return log_expected_improvement(mu, sigma, best, eps, s.ei_form, floor=1e-300)

        def acq_one(u: np.ndarray) -> float:
            if s.acquisition != "logei":
                return float(acq(u[None, :])[0])
            mu, var = gp.predict_one(u, standardised=True)
            return log_ei_scalar(mu, np.sqrt(var), best, eps, s.ei_form, floor=1e-300)

        return acq, acq_one

    def trust_length(self) -> float:
        """The trust region's side now, replayed from the guided evaluations so far (no hidden state).

        TuRBO-1's rule: a value better than the best so far by 1e-3 of its size is a
        success; ``tr_success`` of them in a row double the side (up to the cap),
        ``tr_failure`` failures in a row halve it; below the floor it starts again.
        """
        s = self.settings
        start, floor, cap = s.tr_length
        fail_limit = s.tr_failure or max(4, self.dim)
        length, wins, fails = start, 0, 0
        y = self._y
        best = max(y[: self.n_init]) if len(y) >= self.n_init else -np.inf
        for v in y[self.n_init :]:
            if v > best + 1e-3 * abs(best):
                wins, fails = wins + 1, 0
            else:
                wins, fails = 0, fails + 1
            best = max(best, v)
            if wins == s.tr_success:
                length, wins = min(2 * length, cap), 0
            elif fails == fail_limit:
                length, fails = length / 2, 0
            if length < floor:
                length = start
        return length

    def _region(self) -> tuple[np.ndarray, np.ndarray]:
        """Where EI is maximised: the unit box, or the trust region's cube around the best point."""
        d = self.dim
        if not self.settings.trust_region:
            return np.zeros(d), np.ones(d)
        centre, half = self._U[int(np.argmax(self._y))], self.trust_length() / 2
        return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)

    def _propose(self) -> np.ndarray:
        s, d = self.settings, self.dim
        lo, hi = self._region()
        acq, acq_one = self._acquisition(self._model())
        seen_x, seen_f = [], []

        def neg(u: np.ndarray) -> float:
            f = -acq_one(u)
            seen_x.append(u.copy())
            seen_f.append(f)
            return f

        from scipy.optimize import Bounds, direct

        direct(
            neg,
            Bounds(lo, hi),
            maxfun=s.direct_maxfun,
            maxiter=s.direct_maxfun,
            vol_tol=0.0,
            len_tol=0.0,
        )
        cand_x, cand_f = np.array(seen_x), np.array(seen_f)
        if s.polish:
            order = np.argsort(cand_f)[: s.polish]
            data = np.array(self._U)[np.argsort(self._y)[::-1][: s.polish]]
            near = np.clip(data + 0.01 * self.rng.standard_normal(data.shape), lo, hi)
            starts = np.vstack([cand_x[order], near])
            polished = [self._polish(acq, x0, lo, hi) for x0 in starts]
            cand_x = np.vstack([cand_x, [p[0] for p in polished]])
            cand_f = np.concatenate([cand_f, [p[1] for p in polished]])
        data = np.array(self._U)
        for i in np.argsort(cand_f, kind="stable"):
            if np.isfinite(cand_f[i]) and np.min(np.max(np.abs(data - cand_x[i]), axis=1)) > s.dup_tol:
                return cand_x[i]
        return lo + self.rng.random(d) * (hi - lo)  # every candidate repeats a datum: explore at random

    def _polish(
        self,
        acq: Callable[[np.ndarray], np.ndarray],
        x0: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        h: float = 1e-7,
    ) -> tuple[np.ndarray, float]:
        """L-BFGS-B on -acq from x0 within [lo, hi], with forward differences taken in one batch."""
        d = self.dim

        def fun(u: np.ndarray) -> tuple[float, np.ndarray]:
            pts = np.vstack([u, u + h * np.eye(d)])
            f = -acq(np.clip(pts, 0.0, 1.0))
            f = np.where(np.isfinite(f), f, 1e300)
            return f[0], (f[1:] - f[0]) / h

        from scipy.optimize import minimize as sp_minimize

        res = sp_minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lo, hi)), options={"maxiter": 50})
        return np.clip(res.x, lo, hi), float(res.fun)

    # ---- checkpoints --------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue the run, as plain data (JSON- and YAML-safe)."""
        return {
            "version": 1,
            "settings": dataclasses.asdict(self.settings),
            "bounds": np.column_stack([self.lower, self.upper]).tolist(),
            "n_init": self.n_init,
            "design": [list(map(float, u)) for u in self._design],
            "U": [list(map(float, u)) for u in self._U],
            "y": list(self._y),
            "pending": None if self._pending is None else np.asarray(self._pending, dtype=float).tolist(),
            "lengthscale": self._lengthscale,
            "rng": self.rng.bit_generator.state,
            "elapsed": self.elapsed,
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> ActivePolicySearch:
        """Rebuild an optimiser from ``state_dict()``; it continues the same sequence."""
        if not isinstance(state, dict) or state.get("version") != 1:
            raise ValueError("not an active-policy-search checkpoint (missing or unknown 'version')")
        fields = {f.name for f in dataclasses.fields(BOSettings)}
        unknown = set(state["settings"]) - fields
        if unknown:
            raise ValueError(f"checkpoint has unknown settings: {', '.join(sorted(unknown))}")
        given: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in state["settings"].items()}
        settings = BOSettings(**given)
        opt = cls(state["bounds"], settings=settings, seed=0, _design=False)
        opt.n_init = int(state["n_init"])
        opt._design = [np.array(u) for u in state["design"]]
        opt._U = [np.array(u) for u in state["U"]]
        opt._y = [float(v) for v in state["y"]]
        opt._pending = None if state["pending"] is None else np.array(state["pending"])
        opt._lengthscale = state["lengthscale"]
        opt.rng.bit_generator.state = state["rng"]
        opt._elapsed0, opt._t0 = float(state["elapsed"]), time.monotonic()
        return opt


def maximize(
    fn: Callable[[np.ndarray], float], bounds: ArrayLike, settings: BOSettings | None = None, seed: int = 0
) -> ActivePolicySearch:
    """Run active policy search on ``fn`` over ``bounds`` and return the finished optimiser."""
    return ActivePolicySearch(bounds, settings=settings, seed=seed).run(fn)


def minimize(
    fn: Callable[[np.ndarray], float | np.ndarray], bounds: ArrayLike, settings: BOSettings | None = None, seed: int = 0
) -> ActivePolicySearch:
    """Minimise ``fn`` (test functions): maximises -fn; ``-opt.best_value`` is the minimum found."""
    return ActivePolicySearch(bounds, settings=settings, seed=seed).run(lambda x: -float(fn(x)))
