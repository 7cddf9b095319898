"""Gaussian-process regression: posterior, appends, target updates, duplicates, MAP fitting."""

import numpy as np
import pytest

from hrlkit.gp import GaussianProcess, basis, fit_hyperparameters, kernel_matrix


def dense_posterior(X, y, Xq, kernel, ls, mean, basis_kind, sf2, noise):
    """Eq. 3.10 by explicit inverses on standardised targets: the reference answer."""
    c, s = y.mean(), y.std()
    ys = (y - c) / s
    K = sf2 * kernel_matrix(kernel, X, X, ls) + noise * np.eye(len(X))
    k = sf2 * kernel_matrix(kernel, X, Xq, ls)
    Ki = np.linalg.inv(K)
    var = sf2 - np.sum(k * (Ki @ k), axis=0)
    if mean == "learned":
        H, h = basis(basis_kind, X), basis(basis_kind, Xq)
        A = H.T @ Ki @ H
        beta = np.linalg.solve(A, H.T @ Ki @ ys)
        mu = h @ beta + k.T @ Ki @ (ys - H @ beta)
        R = h.T - H.T @ Ki @ k
        var = var + np.sum(R * np.linalg.solve(A, R), axis=0)
    else:
        m0 = -c / s if mean == "zero" else 0.0
        mu = m0 + k.T @ Ki @ (ys - m0)
    return c + s * mu, s * s * var


@pytest.fixture
def data():
    rng = np.random.default_rng(1)
    X = rng.random((30, 3))
    y = np.sin(3 * X).sum(1) + 5.0 + 0.1 * rng.standard_normal(30)
    return X, y, rng.random((9, 3))


CASES = [
    (k, m, b)
    for k in ("se", "matern32", "matern52")
    for m, b in (
        ("zero", "constant"),
        ("constant", "constant"),
        ("learned", "constant"),
        ("learned", "linear"),
        ("learned", "quadratic"),
    )
]


@pytest.mark.parametrize("kernel,mean,basis_kind", CASES)
@pytest.mark.parametrize("ls", [0.4, [0.3, 0.5, 0.8]])
def test_posterior_matches_dense_computation(data, kernel, mean, basis_kind, ls):
    X, y, Xq = data
    gp = GaussianProcess(kernel, ls, mean, basis_kind, signal_var=1.3, noise=1e-6).fit(X, y)
    mu, var = gp.predict(Xq)
    mu_ref, var_ref = dense_posterior(X, y, Xq, kernel, np.asarray(ls), mean, basis_kind, 1.3, 1e-6)
    np.testing.assert_allclose(mu, mu_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(var, var_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(gp.predict(Xq, return_var=False), mu, atol=1e-10)
    for i in range(3):
        m1, v1 = gp.predict_one(Xq[i])
        assert abs(m1 - mu[i]) < 1e-9 and abs(v1 - var[i]) < 1e-9


def test_posterior_interpolates_data_and_reverts_to_prior_far_away(data):
    X, y, _ = data
    gp = GaussianProcess("se", 0.3, "constant", noise=1e-10).fit(X, y)
    mu, var = gp.predict(X)
    np.testing.assert_allclose(mu, y, atol=1e-5)
    assert np.all(var < 1e-6 * y.var())
    mu_far, var_far = gp.predict(np.full((1, 3), 50.0))
    assert abs(mu_far[0] - y.mean()) < 1e-9 and abs(var_far[0] - y.var()) < 1e-9


@pytest.mark.parametrize("mean,basis_kind", [("constant", "constant"), ("zero", "constant"), ("learned", "linear")])
def test_append_equals_refit(data, mean, basis_kind):
    X, y, Xq = data
    gp = GaussianProcess("matern52", [0.3, 0.5, 0.8], mean, basis_kind).fit(X[:5], y[:5])
    for i in range(5, 30):  # grows the buffer past its capacity several times
        gp.add(X[i], y[i])
    ref = GaussianProcess("matern52", [0.3, 0.5, 0.8], mean, basis_kind).fit(X, y)
    for a, b in zip(gp.predict(Xq), ref.predict(Xq)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
    np.testing.assert_allclose(gp.predict(Xq, return_var=False), ref.predict(Xq, return_var=False), atol=1e-10)
    assert abs(gp.log_marginal_likelihood() - ref.log_marginal_likelihood()) < 1e-8


def test_append_into_reserved_capacity_uses_blocked_solves():
    rng = np.random.default_rng(3)
    X, y = rng.random((600, 4)), rng.standard_normal(600)
    gp = GaussianProcess("matern52", 0.5, noise=1e-6).fit(X[:550], y[:550], capacity=700)
    for i in range(550, 600):
        gp.add(X[i], y[i])
    ref = GaussianProcess("matern52", 0.5, noise=1e-6).fit(X, y)
    Xq = rng.random((5, 4))
    for a, b in zip(gp.predict(Xq), ref.predict(Xq)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-8)


def test_set_targets_equals_refit_without_refactoring(data):
    X, y, Xq = data
    gp = GaussianProcess("se", 0.4, "learned", "linear").fit(X, y)
    L_before = gp._L.copy()
    y2 = y.copy()
    y2[[2, 7]] = [-3.0, 11.0]
    gp.set_targets([-3.0, 11.0], index=[2, 7])
    assert np.array_equal(gp._L, L_before)
    ref = GaussianProcess("se", 0.4, "learned", "linear").fit(X, y2)
    for a, b in zip(gp.predict(Xq), ref.predict(Xq)):
        np.testing.assert_allclose(a, b, atol=1e-10)
    gp.set_targets(y)
    np.testing.assert_allclose(
        gp.predict(Xq)[0], GaussianProcess("se", 0.4, "learned", "linear").fit(X, y).predict(Xq)[0], atol=1e-10
    )


def test_changing_late_targets_re_solves_only_their_blocks_bit_for_bit():
    """In a buffered factor, a target changed at row r re-solves from r's block: the same numbers as a whole solve."""
    from hrlkit.gp import _BLOCK, _solve_lower

    rng = np.random.default_rng(3)
    n = 3 * _BLOCK + 17
    X, y = rng.random((n, 2)), rng.random(n)
    gp = GaussianProcess("matern52", 0.3, noise=1e-4).fit(X, y, capacity=n + 50)  # buffered: the block path
    rows = np.array([2 * _BLOCK + 5, 3 * _BLOCK + 1])
    gp.set_targets([-1.0, 2.0], index=rows)
    whole = _solve_lower(gp._L, gp.n, (gp.y - gp._ref) / gp._sref)
    assert np.array_equal(gp._zu, whole)
    ref = GaussianProcess("matern52", 0.3, noise=1e-4).fit(X, gp.y.copy())
    Xq = rng.random((4, 2))
    np.testing.assert_allclose(gp.predict(Xq)[0], ref.predict(Xq)[0], atol=1e-9)


def test_changing_the_width_refactors(data):
    X, y, Xq = data
    gp = GaussianProcess("se", 0.2).fit(X, y).set_lengthscale(0.6)
    ref = GaussianProcess("se", 0.6).fit(X, y)
    np.testing.assert_allclose(gp.predict(Xq)[0], ref.predict(Xq)[0], atol=1e-12)


def test_duplicate_and_near_duplicate_inputs_do_not_crash(data):
    X, y, _ = data
    Xd = np.vstack([X, X[:5], X[:5] + 1e-13])
    yd = np.concatenate([y, y[:5] + 0.01, y[:5]])
    gp = GaussianProcess("se", 0.5, noise=0.0).fit(Xd, yd)  # singular K: jitter escalates
    assert gp.jitter > 0
    mu, var = gp.predict(X[:5])
    assert np.all(np.isfinite(mu)) and np.all(var > 0)
    inc = GaussianProcess("matern52", 0.5, noise=0.0).fit(X, y)
    for i in range(5):
        inc.add(X[i], y[i])
        inc.add(X[i] + 1e-14, y[i] - 0.01)
    mu, var = inc.predict(X[:5])
    assert np.all(np.isfinite(mu)) and np.all(var > 0)
    assert np.all(np.abs(mu - y[:5]) < 0.05)


def test_variance_is_floored_and_positive(data):
    X, y, _ = data
    gp = GaussianProcess("se", 2.0, noise=1e-12).fit(X, y)
    _, var = gp.predict(X)
    assert np.all(var >= 1e-12 * gp.scale**2)


def test_map_length_scales_find_the_relevant_dimension():
    rng = np.random.default_rng(0)
    X = rng.random((40, 3))
    y = np.sin(6 * X[:, 0])  # only the first input matters
    ls, sf2, noise = fit_hyperparameters(X, y, "matern52", ard=True)
    assert ls[0] < 1.0 and ls[1] > 3 * ls[0] and ls[2] > 3 * ls[0]
    assert sf2 > 0 and noise > 0
    iso, _, _ = fit_hyperparameters(X, y, "matern52", ard=False)
    assert np.ndim(iso) == 0


def test_bad_arguments_are_rejected(data):
    X, y, _ = data
    with pytest.raises(ValueError, match="kernel"):
        GaussianProcess("rbf")
    with pytest.raises(ValueError, match="mean"):
        GaussianProcess(mean="linear")
    with pytest.raises(ValueError, match="targets"):
        GaussianProcess().fit(X, y[:-1])


def test_leave_one_out_prefers_a_quadratic_trend_only_where_the_data_have_one():
    from hrlkit import testfunctions
    from hrlkit.gp import loo_log_predictive

    rng = np.random.default_rng(0)
    X = rng.random((40, 6))
    bowl = np.sum((X - 0.3) ** 2, axis=1)
    bumps = testfunctions.hartmann6(X)  # four Gaussian wells: no quadratic trend
    for ls in (0.5, 1.0):
        assert loo_log_predictive(X, bowl, "matern52", ls, "quadratic") > loo_log_predictive(X, bowl, "matern52", ls)
        assert loo_log_predictive(X, bumps, "matern52", ls, "quadratic") < loo_log_predictive(X, bumps, "matern52", ls)
    assert loo_log_predictive(X[:15], bowl[:15], "matern52", 0.5, "quadratic") == -np.inf  # 13 regressors
