"""Determinism: the same seed gives the same metrics.csv (wall time aside) for every built-in
learner and simulator, in one go or interrupted and resumed from a checkpoint."""

from __future__ import annotations

import csv
import json
import os

import pytest

from conftest import HIERARCHIES, hrlkit_cli
from hrlkit.job import train_run
from hrlkit.registry import get_registry
from hrlkit.runs import RunFolder

BUDGET = [
    "training.steps=10000000",
    "training.eval_every_steps=3000",
    "training.eval_episodes=10",
    "training.checkpoint_every_episodes=5",
]

# (label, file, extra overrides, episodes): every built-in learner on the 5x5 taxi, every simulator.
CASES = [
    ("flat q / taxi", "taxi5x5_flat.yaml", [], 40),
    ("maxq_q / taxi", "taxi5x5.yaml", [], 60),
    (
        "maxq_q α decay / rainy taxi",
        "taxi5x5.yaml",
        ["simulator.params.rainy=true", "defaults.params.alpha_decay=0.8"],
        40,
    ),
    ("mb_maxq / taxi", "taxi5x5.yaml", ["defaults.learner=mb_maxq"], 60),
    ("rar / taxi", "taxi5x5.yaml", ["defaults.learner=rar", "defaults.params={alpha: 0.5, epsilon: 0.1}"], 60),
    ("flat q / gym taxi", "taxi_gym_flat.yaml", [], 30),
    ("maxq_q / gym taxi", "taxi_gym.yaml", [], 40),
    ("flat q / city_hop", "vancouver_hop_flat.yaml", [], 20),
    ("maxq_q / city_hop", "vancouver_hop.yaml", ["tasks.Navigate.learner=maxq_q"], 30),
    ("vnav / city_hop", "vancouver_hop.yaml", [], 30),
]
#: Known to differ after --resume: the learner keeps state that its state_dict() leaves out.
KNOWN_BAD: dict = {}

WALL = ("wall_seconds",)


def _case(label):
    _, file, extra, episodes = next(c for c in CASES if c[0] == label)
    if "rar" in label and get_registry().find("learner", "rar") is None:
        pytest.skip("learner 'rar' is not registered yet")
    return HIERARCHIES / file, BUDGET + extra + [f"training.episodes={episodes}"]


def _rows(rows):
    return [{k: str(v) for k, v in r.items() if k not in WALL} for r in rows]


class _Crash(Exception):
    """Stands in for a SIGKILL."""


@pytest.mark.parametrize(
    "label",
    [pytest.param(c[0], marks=pytest.mark.xfail(reason=KNOWN_BAD[c[0]])) if c[0] in KNOWN_BAD else c[0] for c in CASES],
)
def test_same_seed_same_metrics_even_across_resume(label, tmp_path, monkeypatch):
    path, overrides = _case(label)
    once = train_run(path, overrides, results_dir=tmp_path / "once", run_id="r", plots=False)
    # The second run dies while writing its third checkpoint (episode 15): metrics.csv then holds
    # episodes that the last good checkpoint (episode 10) does not know, which --resume must drop and redo.
    writes = {"n": 0}
    save = RunFolder.save_checkpoint

    def dying_save(self, payload):
        writes["n"] += 1
        if writes["n"] == 3:
            raise _Crash()
        save(self, payload)

    monkeypatch.setattr(RunFolder, "save_checkpoint", dying_save)
    with pytest.raises(_Crash):
        train_run(path, overrides, results_dir=tmp_path / "cut", run_id="r", plots=False)
    monkeypatch.setattr(RunFolder, "save_checkpoint", save)
    cut = RunFolder(tmp_path / "cut" / "r")
    episodes = int(overrides[-1].split("=")[1])
    assert len(cut.read_metrics()) == 15 and cut.load_checkpoint()["progress"]["episode"] == 10
    train_run(path, overrides, results_dir=tmp_path / "cut", run_id="r", resume=True, plots=False)

    expected = _rows(RunFolder(tmp_path / "once" / "r").read_metrics())
    assert len(expected) == episodes
    assert _rows(cut.read_metrics()) == expected
    assert _rows(once["rows"]) == expected
    a, b = (json.loads((tmp_path / d / "r" / "summary.json").read_text()) for d in ("once", "cut"))
    for key in ("wall_seconds", "wall_us_per_step"):
        a.pop(key, None), b.pop(key, None)
    assert a == b


def test_another_seed_gives_other_metrics():
    """The comparison above can fail: a different seed changes the numbers."""
    path, overrides = _case("maxq_q / taxi")
    a = train_run(path, overrides, results_dir=None, seed=1)
    b = train_run(path, overrides, results_dir=None, seed=2)
    assert _rows(a["rows"]) != _rows(b["rows"])


@pytest.mark.skipif(os.name != "posix", reason="PYTHONHASHSEED handling")
def test_another_process_agrees(tmp_path):
    """A CLI process with another string-hash seed (other set and dict orders) gives the same metrics."""
    path, overrides = _case("mb_maxq / taxi")
    here = _rows(train_run(path, overrides, results_dir=None)["rows"])
    seed = "54321" if os.environ.get("PYTHONHASHSEED") != "54321" else "12345"
    res = hrlkit_cli(
        "run",
        str(path),
        *[x for o in overrides for x in ("--set", o)],
        "--results-dir",
        str(tmp_path),
        "--run-id",
        "r",
        "--quiet",
        env={"PYTHONHASHSEED": seed},
    )
    assert res.returncode == 0, res.stderr
    with open(tmp_path / "r" / "metrics.csv") as fh:
        there = [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader(fh)]
    assert there == here


# The continuous simulators take seconds to build (an optimised Latin hypercube, a GP over the map) and to
# step; the default run covers the same seeding and checkpoint machinery with the discrete ones above.
SLOW_CASES = [
    (
        "V_Nav + MAXQ / city_drive",
        "vancouver.yaml",
        ["training.episodes=6", "training.eval_every_steps=0", "training.eval_episodes=3"],
    ),
    (
        "active policy search / parking_lot",
        "follow_buggy.yaml",
        ["tasks.Follow.learner.params.max_evals=6", "tasks.Follow.learner.params.n_init=4"],
    ),
]


@pytest.mark.slow
@pytest.mark.parametrize("label,file,overrides", SLOW_CASES, ids=[c[0] for c in SLOW_CASES])
def test_continuous_simulators_same_seed_same_metrics(label, file, overrides, tmp_path):
    overrides = (
        overrides + [f"tasks.Follow.learner.params.save_weights={tmp_path / 'w.json'}"]
        if "Follow" in " ".join(overrides)
        else overrides
    )
    a = train_run(HIERARCHIES / file, overrides, results_dir=None)
    b = train_run(HIERARCHIES / file, overrides, results_dir=None)
    assert _rows(a["rows"]) == _rows(b["rows"]) and len(a["rows"]) >= 6
