"""The standard test functions: each reaches its stated minimum at its stated minimiser."""

import numpy as np
import pytest

from hrlkit import testfunctions

# (name, dim, closed form): where the minimiser is known in closed form, the value there
# must equal the stated minimum to 1e-9; otherwise (a numerically found root) to 1e-9 too,
# since the minimiser is stored to full precision, and the point must be a local minimum.
CASES = [
    ("sphere", 7),
    ("levy", 9),
    ("ackley", 6),
    ("rosenbrock", 10),
    ("rastrigin", 10),
    ("griewank", 15),
    ("schwefel", 6),
    ("styblinski_tang", 20),
    ("zakharov", 8),
    ("dixon_price", 10),
    ("michalewicz", 10),
    ("rotated_hyper_ellipsoid", 15),
    ("elliptic", 10),
    ("powell", 12),
]


@pytest.mark.parametrize("name, dim", CASES)
def test_the_stated_minimiser_gives_the_stated_minimum_inside_the_box(name, dim):
    f = testfunctions.get(name, dim)
    assert f.dim == dim and f.name == f"{name}{dim}"
    assert np.all(f.bounds[:, 0] <= f.x_min) and np.all(f.x_min <= f.bounds[:, 1])
    assert abs(f(f.x_min) - f.f_min) <= 1e-9 * max(1.0, abs(f.f_min))


@pytest.mark.parametrize("name, dim", CASES)
def test_no_nearby_point_or_random_point_is_lower(name, dim):
    f = testfunctions.get(name, dim)
    rng = np.random.default_rng(0)
    lo, hi = f.bounds[:, 0], f.bounds[:, 1]
    near = np.clip(f.x_min + 1e-4 * (hi - lo) * rng.standard_normal((200, dim)), lo, hi)
    far = lo + rng.random((2000, dim)) * (hi - lo)
    assert f(near).min() >= f.f_min - 1e-9
    assert f(far).min() > f.f_min


def test_known_values_from_the_literature():
    # Surjanovic & Bingham: Michalewicz's minimum in 2, 5 and 10 dimensions.
    for dim, value in ((2, -1.8013), (5, -4.687658), (10, -9.66015)):
        assert testfunctions.get("michalewicz", dim).f_min == pytest.approx(value, abs=1e-4)
    assert testfunctions.get("styblinski_tang", 3).f_min == pytest.approx(-39.16616570377142 * 3, abs=1e-9)
    assert testfunctions.get("schwefel", 2).x_min == pytest.approx([420.9687, 420.9687], abs=1e-4)
    # Rosenbrock's valley: (0, 0) is 1 above its floor, (-1, 1) is 4.
    assert testfunctions.get("rosenbrock", 2)([0.0, 0.0]) == 1.0
    assert testfunctions.get("rosenbrock", 2)([-1.0, 1.0]) == 4.0


def test_elliptic_is_ill_conditioned_by_a_factor_of_a_million():
    f = testfunctions.get("elliptic", 10)
    e = np.eye(10)
    assert f(e[-1]) / f(e[0]) == pytest.approx(1e6)


def test_a_batch_gives_the_same_values_as_single_points():
    for name in testfunctions.NAMES:
        f = testfunctions.get(name, 8)
        X = f.bounds[:, 0] + np.random.default_rng(1).random((5, f.dim)) * (f.bounds[:, 1] - f.bounds[:, 0])
        assert np.allclose(f(X), [f(x) for x in X], rtol=1e-12, atol=0)


def test_powell_needs_a_multiple_of_four():
    with pytest.raises(ValueError, match="multiple of 4"):
        testfunctions.get("powell", 10)


def test_unknown_name_lists_the_names():
    with pytest.raises(ValueError, match="rastrigin"):
        testfunctions.get("rastrigan", 10)


def test_shifted_moves_the_minimiser_off_the_centre_and_keeps_the_minimum():
    f = testfunctions.get("rastrigin", 10)
    g = testfunctions.shifted(f, 0.4, seed=3)
    centre = f.bounds.mean(axis=1)
    assert g.name == "rastrigin10s" and g.f_min == f.f_min
    assert abs(g(g.x_min) - g.f_min) <= 1e-9
    assert np.max(np.abs(g.x_min - centre)) > 0.5  # the old minimiser, the centre, is now a poor point
    assert g(centre) > 10.0
    assert np.array_equal(g.x_min, testfunctions.shifted(f, 0.4, seed=3).x_min)  # reproducible
    with pytest.raises(ValueError, match="out of its box"):
        testfunctions.shifted(testfunctions.get("schwefel", 6), 0.9, seed=0)
