"""Scale-out: seeds and sweep points run on a local Ray instance give the local executor's results."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import HIERARCHIES
from hrlkit.errors import ConfigError, RunError
from hrlkit.experiment import Arm, run_arms
from hrlkit.loader import load_hierarchy
from hrlkit.parallel import current_executor, run_parallel, use_executor

TAXI = HIERARCHIES / "taxi5x5.yaml"
SMALL = ["training.steps=2000", "training.eval_every_steps=1000", "training.eval_episodes=20"]


def _without_wall(row: dict) -> dict:
    return {k: v for k, v in row.items() if "wall" not in k and k != "job_seconds"}


def _main(capsys, *args):
    from hrlkit.cli import main

    try:
        rc = main(list(args))
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    return rc, capsys.readouterr().err


def test_cli_refuses_an_address_without_ray(capsys):
    rc, err = _main(capsys, "experiment", "taxi", "--address", "auto")
    assert rc == 2 and err == "error: --address is the address of a Ray cluster: use it with --executor ray\n"
    rc, err = _main(capsys, "sweep", str(TAXI), "--executor", "dask", "--grid", "training.seed=1")
    assert rc == 2 and "invalid choice: 'dask'" in err


def test_sweep_grid_errors_are_one_line(capsys, tmp_path):
    rc, err = _main(
        capsys, "sweep", str(TAXI), "--grid", "defaults.learner=maxq_q,maxq_qq", "--results-dir", str(tmp_path)
    )
    assert rc == 2 and len(err.splitlines()) == 1
    assert "unknown learner 'maxq_qq' (did you mean 'maxq_q'?)" in err
    assert not (tmp_path / "sweep-taxi5x5").exists()  # nothing ran
    rc, err = _main(capsys, "sweep", str(TAXI), "--grid", "training.seed")
    assert rc == 2 and "--grid training.seed: error: expected KEY=V1,V2" in err
    rc, err = _main(capsys, "sweep", str(TAXI))
    assert rc == 2 and "needs at least one --grid" in err
    use_executor("local")


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance for the module (starting one takes seconds)."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()
    use_executor("local")


def test_run_arms_on_ray_equals_local(local_ray, tmp_path):
    arms = [Arm("taxi5x5", "MAXQ-Q", TAXI, SMALL), Arm("taxi5x5", "flat Q", HIERARCHIES / "taxi5x5_flat.yaml", SMALL)]
    here = run_arms(arms, 2, tmp_path / "local", jobs=1, executor="local")
    there = run_arms(arms, 2, tmp_path / "ray", jobs=None, executor="ray")
    for label in here:
        a = [(r["seed"], _without_wall(r["summary"]), [c[:2] + c[3:] for c in r["curve"]]) for r in here[label]["runs"]]
        b = [
            (r["seed"], _without_wall(r["summary"]), [c[:2] + c[3:] for c in r["curve"]]) for r in there[label]["runs"]
        ]
        assert a == b
    with open(tmp_path / "local" / "runs.csv") as fa, open(tmp_path / "ray" / "runs.csv") as fb:
        assert [_without_wall(r) for r in csv.DictReader(fa)] == [_without_wall(r) for r in csv.DictReader(fb)]
    # Different seeds did different things (the comparison can fail).
    runs = here["taxi5x5 / MAXQ-Q"]["runs"]
    assert (
        runs[0]["summary"]["final_eval_return"] != runs[1]["summary"]["final_eval_return"]
        or runs[0]["curve"] != runs[1]["curve"]
    )


def test_sweep_cli_on_ray_equals_local(local_ray, tmp_path):
    from hrlkit.cli import main

    args = [
        "sweep",
        str(TAXI),
        "--grid",
        "defaults.learner=maxq_q,q_learning",
        "--set",
        SMALL[0],
        "--set",
        SMALL[1],
        "--set",
        SMALL[2],
        "--seeds",
        "2",
        "--results-dir",
        str(tmp_path),
    ]
    assert main(args + ["--name", "local", "--jobs", "1"]) == 0
    assert main(args + ["--name", "ray", "--executor", "ray"]) == 0
    assert current_executor() == ("ray", None)
    use_executor("local")
    a, b = (json.loads((tmp_path / n / "summary.json").read_text()) for n in ("local", "ray"))
    assert a == b and len(a["points"]) == 2
    with open(tmp_path / "local" / "runs.csv") as fa, open(tmp_path / "ray" / "runs.csv") as fb:
        assert [_without_wall(r) for r in csv.DictReader(fa)] == [_without_wall(r) for r in csv.DictReader(fb)]


def test_a_user_error_in_a_ray_job_stays_a_user_error(local_ray, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("format_version: 1\nsimulator: taxy\ntasks: {Root: {action: North}}\n")
    with pytest.raises(ConfigError) as info:
        run_parallel(load_hierarchy, [{"path": str(bad)}], executor="ray")
    assert (
        str(info.value) == f"{bad}:2:12: error: unknown simulator 'taxy' (did you mean 'taxi'?); "
        f"allowed: {info.value.diagnostics[0].message.split('allowed: ')[1]}"
    )


def test_unknown_executor_is_refused():
    with pytest.raises(RunError, match="unknown executor 'rey' \\(did you mean 'ray'\\?\\)"):
        run_parallel(load_hierarchy, [], executor="rey")


def test_config_errors_keep_their_positions_across_processes(tmp_path):
    """A ConfigError pickled to and from a worker (process pool or Ray) keeps every FILE:LINE:COL line."""
    import pickle

    bad = tmp_path / "bad.yaml"
    bad.write_text("format_version: 1\nsimulator: taxy\ntasks: {Root: {actoin: North}}\n")
    with pytest.raises(ConfigError) as info:
        load_hierarchy(bad)
    again = pickle.loads(pickle.dumps(info.value))
    assert type(again) is ConfigError and str(again) == str(info.value)
    assert again.diagnostics == info.value.diagnostics
