"""Expected improvement (both forms), log-EI and UCB."""

import numpy as np
import pytest
from scipy.stats import norm

from hrlkit.acquisition import (
    expected_improvement,
    log_ei_scalar,
    log_expected_improvement,
    log_h,
    upper_confidence_bound,
)

MU = np.array([0.0, 1.0, -1.0, 0.3, 2.5, -3.0])
SIGMA = np.array([1.0, 0.5, 2.0, 0.1, 1.5, 0.7])
BEST = 0.2


def test_ei_matches_the_closed_form_of_jones_et_al():
    z = (MU - BEST) / SIGMA
    ref = (MU - BEST) * norm.cdf(z) + SIGMA * norm.pdf(z)
    np.testing.assert_allclose(expected_improvement(MU, SIGMA, BEST), ref, rtol=1e-12)
    ref_eps = (MU - BEST) * norm.cdf(z) + 2.5 * SIGMA * norm.pdf(z)
    np.testing.assert_allclose(expected_improvement(MU, SIGMA, BEST, eps=2.5), ref_eps, rtol=1e-12)


def test_thesis_form_uses_sigma_squared():
    d = (MU - BEST) / SIGMA**2
    ref = (MU - BEST) * norm.cdf(d) + 0.7 * SIGMA**2 * norm.pdf(d)
    np.testing.assert_allclose(expected_improvement(MU, SIGMA, BEST, eps=0.7, form="thesis"), ref, rtol=1e-12)
    lei = log_expected_improvement(MU, SIGMA, BEST, eps=0.7, form="thesis")
    np.testing.assert_allclose(np.exp(lei[ref > 0]), ref[ref > 0], rtol=1e-10)
    assert np.all(lei[ref < 0] == -np.inf)  # eps < 1: far below V_max the "EI" is negative


def test_ei_matches_monte_carlo():
    rng = np.random.default_rng(0)
    samples = rng.standard_normal(1_000_000)
    for mu, sigma in zip(MU, SIGMA):
        improvement = np.maximum(0.0, mu + sigma * samples - BEST)
        se = improvement.std() / np.sqrt(len(samples))
        assert abs(improvement.mean() - expected_improvement(mu, sigma, BEST)) < 4 * se + 1e-12


def test_ei_is_zero_where_the_variance_is_zero():
    ei = expected_improvement(np.array([5.0, -5.0, 0.2]), np.zeros(3), BEST)
    np.testing.assert_array_equal(ei, 0.0)
    assert np.all(log_expected_improvement(np.array([5.0, -5.0]), np.zeros(2), BEST) == -np.inf)
    assert expected_improvement(5.0, 0.0, BEST, form="thesis") == 0.0


@pytest.mark.parametrize("eps", [1.0, 2.0, 0.5])
def test_log_ei_equals_log_of_ei_where_representable(eps):
    z = np.linspace(-25, 6, 200)
    mu, sigma = BEST + 0.3 * z, np.full_like(z, 0.3)
    ei = expected_improvement(mu, sigma, BEST, eps=eps)
    ok = ei > 1e-250
    np.testing.assert_allclose(log_expected_improvement(mu, sigma, BEST, eps=eps)[ok], np.log(ei[ok]), rtol=1e-9)
    for m, s in zip(mu[ok][::10], sigma[ok][::10]):
        assert abs(log_ei_scalar(m, s, BEST, eps) - np.log(expected_improvement(m, s, BEST, eps))) < 1e-9 * max(
            1, abs(np.log(expected_improvement(m, s, BEST, eps)))
        )


def test_log_ei_stays_finite_and_increasing_where_ei_underflows():
    z = -np.logspace(1.6, 9, 50)[::-1]  # from -1e9 up to about -40
    ei = expected_improvement(z, np.ones_like(z), 0.0)
    assert np.all(ei == 0.0)  # EI itself is a flat zero surface here
    lei = log_expected_improvement(z, np.ones_like(z), 0.0)
    assert np.all(np.isfinite(lei)) and np.all(np.diff(lei) > 0)
    # asymptote log h(z) ~ -z^2/2 - log(2 pi)/2 - 2 log|z|
    np.testing.assert_allclose(log_h(np.array([-1e3])), -0.5e6 - 0.5 * np.log(2 * np.pi) - 2 * np.log(1e3), rtol=1e-9)


def test_log_h_is_continuous_across_its_branches():
    for t0 in (-1.0, -1.0 / np.sqrt(np.finfo(float).eps)):
        a, b = log_h(np.array([t0 * (1 - 1e-9), t0 * (1 + 1e-9)]))
        assert abs(a - b) < 1e-6 * max(1.0, abs(a))


def test_exploitative_eps_has_negative_region_floored_for_optimisers():
    lei = log_expected_improvement(np.array([-30.0]), np.array([1.0]), 0.0, eps=0.5)
    assert lei[0] == -np.inf
    floored = log_expected_improvement(np.array([-30.0, -20.0]), np.array([1.0, 1.0]), 0.0, eps=0.5, floor=1e-300)
    assert np.all(np.isfinite(floored)) and floored[1] > floored[0]


def test_ucb():
    np.testing.assert_allclose(upper_confidence_bound(MU, SIGMA, 2.0), MU + 2.0 * SIGMA)


def test_unknown_form_is_rejected():
    with pytest.raises(ValueError, match="form"):
        expected_improvement(MU, SIGMA, BEST, form="sigma3")


@pytest.mark.parametrize("eps", [0.5, 2.0])
def test_log_ei_is_accurate_far_above_the_incumbent(eps):
    # EI -> mu - best when z is huge; the eps-term must not cancel the digits away
    for z in (40.0, 1e3, 1e8):
        assert log_ei_scalar(z, 1.0, 0.0, eps) == pytest.approx(np.log(z), rel=1e-12)
        assert log_expected_improvement(np.array([z]), np.array([1.0]), 0.0, eps)[0] == pytest.approx(
            np.log(z), rel=1e-12
        )
