"""Active policy search (Algorithm 2): design, convergence, stopping, checkpoint/resume."""

import json

import numpy as np
import pytest

from hrlkit import testfunctions
from hrlkit.bayesopt import ActivePolicySearch, BOSettings, maximize, minimize, schedule

BRANIN = testfunctions.get("branin")
FAST = dict(direct_maxfun=300, polish=2)  # small acquisition budgets keep the tests quick


def test_initial_design_is_a_latin_hypercube_in_the_box():
    opt = ActivePolicySearch(dim=5, settings=BOSettings(max_evals=15), seed=3)
    assert opt.n_init == 15
    X = []
    for _ in range(15):
        x = opt.ask()
        X.append(x)
        opt.tell(x, 0.0)
    U = (np.array(X) + 1.0) / 2.0  # the default box is (-1, 1)^d
    for j in range(5):  # one point in each of the 15 strata per dimension
        assert sorted(np.floor(U[:, j] * 15).astype(int)) == list(range(15))


def test_finds_the_minimum_of_branin():
    """Budget: within 0.05 of 0.397887 in at most 60 evaluations (6 Latin-hypercube points), 3 seeds."""
    for seed in range(3):
        opt = minimize(BRANIN, BRANIN.bounds, BOSettings(max_evals=60, **FAST), seed=seed)
        assert opt.n_evals == 60
        assert -opt.best_value - BRANIN.f_min < 0.05, (seed, -opt.best_value)
        assert abs(BRANIN(opt.best_x) + opt.best_value) < 1e-12


def test_thesis_settings_also_converge_on_branin():
    """The thesis's recipe: Gaussian kernel, widths annealed, eps annealed, eq. 3.11 literally."""
    s = BOSettings(
        max_evals=60,
        kernel="se",
        hyperparameters="anneal",
        eps=(2.0, 0.5),
        ei_form="thesis",
        acquisition="ei",
        mean="learned",
        **FAST,
    )
    opt = minimize(BRANIN, BRANIN.bounds, s, seed=0)
    assert -opt.best_value - BRANIN.f_min < 0.5


def run_with_checkpoint(settings, stop_at, total, seed=0):
    """Run to ``stop_at`` evaluations, checkpoint through JSON, resume, finish at ``total``."""
    f = lambda x: -BRANIN(x)
    opt = ActivePolicySearch(BRANIN.bounds, settings=settings, seed=seed)
    while opt.n_evals < stop_at:
        x = opt.ask()
        opt.tell(x, f(x))
    opt.ask()  # a pending proposal is part of the state
    opt = ActivePolicySearch.from_state_dict(json.loads(json.dumps(opt.state_dict())))
    while opt.n_evals < total:
        x = opt.ask()
        opt.tell(x, f(x))
    return opt.X


@pytest.mark.parametrize("hyper", ["map", "anneal"])
def test_resumed_run_makes_the_same_proposals(hyper):
    s = BOSettings(max_evals=14, hyperparameters=hyper, **FAST)
    ref = ActivePolicySearch(BRANIN.bounds, settings=s, seed=0).run(lambda x: -BRANIN(x)).X
    for stop_at in (4, 9):  # inside the design, and in the guided phase
        np.testing.assert_array_equal(run_with_checkpoint(s, stop_at, 14), ref)


def test_stopping_criteria():
    s = BOSettings(max_evals=None, target=-0.5, **FAST)
    opt = minimize(BRANIN, BRANIN.bounds, s, seed=1)
    assert -opt.best_value <= 0.5 and opt.n_evals < 100
    opt = ActivePolicySearch(dim=2, settings=BOSettings(max_evals=None, time_budget=0.0), seed=0)
    assert opt.done()
    assert maximize(lambda x: -np.sum(x**2), [(-1, 1)] * 2, BOSettings(max_evals=8, **FAST)).n_evals == 8


def test_never_proposes_a_point_it_already_has():
    s = BOSettings(max_evals=20, n_init=4, **FAST)
    opt = maximize(lambda x: 1.0, [(-1, 1)] * 2, s, seed=0)  # flat: nothing to prefer
    U = (opt.X + 1) / 2
    dist = np.max(np.abs(U[:, None, :] - U[None, :, :]), axis=2) + np.eye(len(U))
    assert dist.min() > s.dup_tol


def test_schedules():
    assert schedule("linear", 2.0, 0.5, 0.0) == 2.0 and schedule("linear", 2.0, 0.5, 1.0) == 0.5
    assert schedule("linear", 2.0, 0.5, 0.5) == 1.25
    assert schedule("geometric", 1.0, 0.01, 0.5) == pytest.approx(0.1)
    assert schedule("constant", 3.0, 0.1, 0.7) == 3.0
    assert schedule("linear", 2.0, 0.5, 7.0) == 0.5


def test_bad_settings_and_values_are_rejected():
    with pytest.raises(ValueError, match="kernel"):
        ActivePolicySearch(dim=2, settings=BOSettings(kernel="rbf"))
    with pytest.raises(ValueError, match="bounds"):
        ActivePolicySearch([(1.0, 0.0)])
    opt = ActivePolicySearch(dim=2)
    with pytest.raises(ValueError, match="finite"):
        opt.tell(opt.ask(), float("nan"))
    with pytest.raises(ValueError, match="checkpoint"):
        ActivePolicySearch.from_state_dict({"version": 99})


def test_target_transforms_keep_the_order_and_tame_outliers():
    from hrlkit.bayesopt import transform_targets

    y = np.array([-110.0, -3000.0, -150.0, -900.0, -2500.0, -120.0])
    for kind in ("rank", "log"):
        t = transform_targets(kind, y)
        assert list(np.argsort(t)) == list(np.argsort(y)), kind
    r = transform_targets("rank", y)
    assert np.allclose(np.sort(r), -np.sort(r)[::-1])  # symmetric normal scores
    lg = transform_targets("log", y)
    assert lg.max() == 0.0 and (lg[2] - lg[0]) / (lg[1] - lg[0]) > (y[2] - y[0]) / (y[1] - y[0])


def test_a_batch_of_the_design_gives_the_same_sequence_as_one_at_a_time():
    s = BOSettings(max_evals=9, n_init=6, transform="rank", **FAST)
    f = lambda x: -BRANIN(x)
    one = ActivePolicySearch(BRANIN.bounds, settings=s, seed=7)
    while one.n_evals < 8:
        x = one.ask()
        one.tell(x, f(x))
    batch = ActivePolicySearch(BRANIN.bounds, settings=s, seed=7)
    X = batch.ask_batch()
    assert X.shape == (6, 2)
    for i in (3, 0, 5, 1, 4, 2):  # told back in any order
        batch.tell(X[i], f(X[i]))
    for _ in range(2):
        x = batch.ask_batch()[0]
        batch.tell(x, f(x))
    assert np.allclose(sorted(map(tuple, one.X[:6])), sorted(map(tuple, batch.X[:6])))
    assert np.allclose(one.X[6:8], batch.X[6:8])


def test_auto_mean_finds_the_bottom_of_a_bowl_that_the_constant_mean_does_not():
    """mean="auto" with a quadratic basis: on Sphere-6 it reaches 1e-6 within 26 evaluations
    (18 design points), where the default constant mean stays above 1e-3; on Hartmann-6,
    where a quadratic trend predicts worse, it keeps the constant mean for most steps."""
    sphere = testfunctions.get("sphere", 6)
    auto = minimize(sphere, sphere.bounds, BOSettings(max_evals=26, mean="auto", basis="quadratic", **FAST), 0)
    plain = minimize(sphere, sphere.bounds, BOSettings(max_evals=26, **FAST), 0)
    assert -auto.best_value < 1e-6 < 1e-3 < -plain.best_value, (-auto.best_value, -plain.best_value)
    chosen = []
    opt = ActivePolicySearch(
        np.tile([0.0, 1.0], (6, 1)), settings=BOSettings(max_evals=26, mean="auto", basis="quadratic", **FAST), seed=0
    )
    choose = opt._choose_mean
    opt._choose_mean = lambda *a: chosen.append(choose(*a)) or chosen[-1]
    opt.run(lambda u: -testfunctions.hartmann6(u[None, :])[0])
    assert len(chosen) == 8 and chosen.count("constant") >= 6, chosen


def test_trust_region_keeps_every_proposal_in_its_cube_around_the_best_point():
    """trust_region=True: each guided point lies within half the region's side (max-norm, unit box)
    of the best point told so far; without it the same run leaves that cube."""
    f = testfunctions.get("rastrigin", 4)
    lo, hi = f.bounds[:, 0], f.bounds[:, 1]
    box = np.tile([0.0, 1.0], (4, 1))

    def run(settings):
        opt = ActivePolicySearch(box, settings=BOSettings(max_evals=24, n_init=8, **FAST, **settings), seed=1)
        gaps = []
        while not opt.done():
            u = opt.ask()
            if opt.n_evals >= opt.n_init:
                gaps.append((np.max(np.abs(u - opt.best_x)), opt.trust_length()))
            opt.tell(u, -f(lo + u * (hi - lo)))
        return gaps

    inside = run({"trust_region": True, "tr_length": (0.2, 0.05, 0.4)})
    assert len(inside) == 16 and all(gap <= side / 2 + 1e-12 for gap, side in inside), inside
    assert any(gap > 0.2 for gap, _ in run({}))


def test_trust_region_side_doubles_after_successes_halves_after_failures_and_restarts():
    s = BOSettings(trust_region=True, tr_length=(0.8, 0.1, 1.6), tr_success=2, tr_failure=3, n_init=2)
    opt = ActivePolicySearch(dim=2, settings=s, seed=0)
    for v in (0.0, 1.0):  # the design: best 1.0
        opt.tell(opt.ask(), v)
    assert opt.trust_length() == 0.8
    for v in (2.0, 3.0):  # two successes: doubled
        opt.tell(np.zeros(2), v)
    assert opt.trust_length() == 1.6
    for _ in range(3 * 4):  # 1.6 -> 0.8 -> 0.4 -> 0.2 -> 0.1 after three failures each
        opt.tell(np.zeros(2), 0.0)
    assert opt.trust_length() == 0.1
    for _ in range(3):  # below the floor it starts again
        opt.tell(np.zeros(2), 0.0)
    assert opt.trust_length() == 0.8
    # The side is replayed from the data, so a checkpoint restores it.
    assert ActivePolicySearch.from_state_dict(json.loads(json.dumps(opt.state_dict()))).trust_length() == 0.8
    with pytest.raises(ValueError, match="tr_length"):
        BOSettings(tr_length=(0.8, 1.0, 1.6)).check()


def test_the_wide_suite_runs_in_quick_mode_and_judges_every_function(tmp_path):
    """bo-functions with suite="wide", quick: three functions in 4-D, each with a row per baseline."""
    from hrlkit.plugins.experiments import bo_functions

    summary = bo_functions.run(tmp_path, jobs=1, seeds=1, bayes_opt_seeds=0, quick=True, suite="wide")
    assert summary["suite"] == "wide"
    assert summary["settings"]["ours"]["trust_region"] and summary["settings"]["ours"]["transform"] == "log"
    goals = summary["goals"]["ours"]
    rows = goals["functions"]
    assert list(rows) == ["rosenbrock4", "dixon_price4", "elliptic4s"]
    for name, row in rows.items():
        ours = summary["methods"]["ours"][name]["at_budget"]
        assert ours["evaluations"] == 20 and row["ours_20"] == ours["median"]
        if "cma_40" in row:  # cma is a benchmark-only dependency
            assert row["vs_cma"] == ("win" if row["ours_20"] < row["cma_40"] else "loss")
        assert row["vs_random"] in ("win", "tie", "loss")
    verdict = goals["no function worse than random@500"]
    assert verdict["of"] == 3 and verdict["met"] == (not verdict["worse"])
    assert (tmp_path / "best_vs_evals.png").stat().st_size > 10_000


def test_bo_functions_takes_its_suite_from_set_and_rejects_other_set_options(tmp_path, capsys):
    from hrlkit.cli import main
    from hrlkit.errors import RunError
    from hrlkit.plugins.experiments import bo_functions

    base = ["experiment", "bo-functions", "--results-dir", str(tmp_path)]
    assert main(base + ["--set", "suite=wider"]) == 2
    assert "--set suite=wider: suite must be one of five, wide" in capsys.readouterr().err
    assert main(base + ["--set", "training.seed=3"]) == 2
    assert "bo-functions runs no hierarchy, so --set training.seed=3" in capsys.readouterr().err
    assert main(base + ["--set", "suit=wide"]) == 2
    assert "has no setting 'suit' (did you mean 'suite'?)" in capsys.readouterr().err
    assert not (tmp_path / "bo-functions").exists()
    with pytest.raises(RunError, match="unknown suite 'wider'"):
        bo_functions._suite("wider", quick=False)
    names = [(name, dim) for name, dim, _ in bo_functions._suite("wide", quick=False)]
    assert len(names) >= 10 and all(6 <= dim <= 20 for _, dim in names)


def test_n_init_per_dim_sizes_the_design_and_its_default_is_three_per_dimension():
    assert ActivePolicySearch(dim=7).n_init == 21
    assert ActivePolicySearch(dim=10, settings=BOSettings(n_init_per_dim=1.5)).n_init == 15
    assert ActivePolicySearch(dim=10, settings=BOSettings(n_init=4, n_init_per_dim=1.5)).n_init == 4
    with pytest.raises(ValueError, match="n_init_per_dim"):
        BOSettings(n_init_per_dim=0.0).check()
