"""Acquisition functions for Bayesian active learning (thesis §3.2, eq. 3.9 and 3.11).

Maximisation convention: ``best`` is the best value so far, V_max, and a point is
worth sampling where the posterior promises values above it.

Expected improvement, standard form (Jones, Schonlau & Welch 1998) with the
thesis's exploration multiplier eps on the uncertainty term (the default)::

    EI(x) = (mu - V_max) Phi(z) + eps * sigma * phi(z),   z = (mu - V_max) / sigma

The thesis's eq. 3.11 as printed (``form="thesis"``) has sigma^2 in both places::

    EI(x) = (mu - V_max) Phi(d) + eps * sigma^2 * phi(d),  d = (mu - V_max) / sigma^2

Both are 0 where the variance is 0. Both are ``s * h_eps(t)`` with
``h_eps(t) = t Phi(t) + eps phi(t)``: ``s = sigma, t = z`` for the standard form,
``s = sigma^2, t = d`` for the thesis's. With eps = 1 the standard form is the
exact expectation E[max(0, V(x) - V_max)]; eps > 1 favours exploration, eps < 1
exploitation (then EI can be negative far below V_max).

log-EI (Ament et al., NeurIPS 2023) evaluates ``log s + log h_eps(t)`` without
forming h, which underflows to 0 for t below about -38 and flattens the
surface late in a run. For t <= -1 it uses ``scipy.special.erfcx``:
``log h_1(t) = -t^2/2 - log(2 pi)/2 + log1mexp(log(erfcx(-t/sqrt 2) |t|) + log(pi/2)/2)``.

UCB: ``mu + beta * sigma``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import erfcx, ndtr

_C1 = 0.5 * np.log(2.0 * np.pi)
_C2 = 0.5 * np.log(0.5 * np.pi)
_ASYMPTOTIC = -1.0 / np.sqrt(np.finfo(float).eps)  # below this, log h(t) ~ -t^2/2 - c1 - 2 log|t|
FORMS = ("jones", "thesis")


def _improvement_args(mu: ArrayLike, sigma: ArrayLike, best: float, form: str) -> tuple[np.ndarray, np.ndarray]:
    mu, sigma = np.asarray(mu, dtype=float), np.asarray(sigma, dtype=float)
    if form not in FORMS:
        raise ValueError(f"unknown EI form {form!r}; choose 'jones' or 'thesis'")
    s = sigma if form == "jones" else sigma**2
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (mu - best) / s
    return s, t


def _log1mexp(x: np.ndarray) -> np.ndarray:
    """log(1 - exp(x)) for x < 0, accurate on both sides of -log 2."""
    return np.where(x > -np.log(2.0), np.log(-np.expm1(x)), np.log1p(-np.exp(x)))


def log_h(t: ArrayLike) -> np.ndarray:
    """log(t Phi(t) + phi(t)) computed stably for every t (Ament et al. 2023, eq. 9)."""
    t = np.asarray(t, dtype=float)
    with np.errstate(all="ignore"):  # every branch is computed everywhere; np.where keeps the valid one
        direct = np.log(t * ndtr(t) + np.exp(-0.5 * t * t - _C1))
        tail = -0.5 * t * t - _C1
        mid = tail + _log1mexp(np.log(erfcx(-t / np.sqrt(2.0)) * np.abs(t)) + _C2)
        far = tail - 2.0 * np.log(np.abs(t))
        return np.where(t > -1.0, direct, np.where(t > _ASYMPTOTIC, mid, far))


def _log_h_scalar(t: float) -> float:
    """``log_h`` for one float: the same three branches without array overhead."""
    if t > -1.0:
        return math.log(t * float(ndtr(t)) + math.exp(-0.5 * t * t - _C1))
    if t > _ASYMPTOTIC:
        x = math.log(float(erfcx(-t / math.sqrt(2.0))) * -t) + _C2
        return -0.5 * t * t - _C1 + (math.log(-math.expm1(x)) if x > -math.log(2.0) else math.log1p(-math.exp(x)))
    return -0.5 * t * t - _C1 - 2.0 * math.log(-t)


def log_ei_scalar(
    mu: float, sigma: float, best: float, eps: float = 1.0, form: str = "jones", floor: float | None = None
) -> float:
    """``log_expected_improvement`` for one point, about 10x faster (an optimiser's inner loop)."""
    s = sigma if form == "jones" else sigma * sigma
    if not s > 0.0:
        return -math.inf
    t = (mu - best) / s
    lh1 = _log_h_scalar(t)
    if eps == 1.0:
        return math.log(s) + lh1
    lphi = -0.5 * t * t - _C1
    q = (eps - 1.0) * math.exp(lphi - lh1)  # (eps - 1) phi / h_1
    if q > -1.0:
        return math.log(s) + lh1 + math.log1p(q)
    return -math.inf if floor is None else math.log(s) + lphi + math.log(floor)


def expected_improvement(
    mu: ArrayLike, sigma: ArrayLike, best: float, eps: float = 1.0, form: str = "jones"
) -> np.ndarray:
    """EI at posterior mean ``mu`` and standard deviation ``sigma``; 0 where sigma == 0."""
    s, t = _improvement_args(mu, sigma, best, form)
    pos = s > 0
    tp = np.where(pos, t, 0.0)
    ei = s * (tp * ndtr(tp) + eps * np.exp(-0.5 * tp**2 - _C1))
    return np.where(pos, ei, 0.0)


def log_expected_improvement(
    mu: ArrayLike, sigma: ArrayLike, best: float, eps: float = 1.0, form: str = "jones", floor: float | None = None
) -> np.ndarray:
    """log EI, finite wherever EI > 0 even when EI underflows; -inf where sigma == 0.

    With eps < 1 the bracket ``h_eps = h_1 - (1 - eps) phi`` can be <= 0: the
    result is then -inf, or with ``floor`` given (e.g. 1e-300), ``log s + log
    phi(t) + log(floor)`` -- still rising towards the region where EI > 0, which
    is what an optimiser of the acquisition needs.
    """
    s, t = _improvement_args(mu, sigma, best, form)
    pos = s > 0
    tp = np.where(pos, t, 0.0)
    lh1 = log_h(tp)
    if eps == 1.0:
        lh = lh1
    else:  # h_eps = h_1 (1 + q), q = (eps - 1) phi / h_1
        lphi = -0.5 * tp**2 - _C1
        q = (eps - 1.0) * np.exp(lphi - lh1)
        with np.errstate(all="ignore"):
            lh = np.where(q > -1.0, lh1 + np.log1p(q), -np.inf if floor is None else lphi + np.log(floor))
    with np.errstate(divide="ignore"):
        return np.where(pos, np.log(np.where(pos, s, 1.0)) + lh, -np.inf)


def upper_confidence_bound(mu: ArrayLike, sigma: ArrayLike, beta: float = 2.0) -> np.ndarray:
    """UCB = mu + beta * sigma (maximisation)."""
    return np.asarray(mu, dtype=float) + beta * np.asarray(sigma, dtype=float)
