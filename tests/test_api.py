"""The Python API (issue 15, item 5): train, load_run, Run.evaluate/policy/metrics, and the page that documents it."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml

import hrlkit
from conftest import HIERARCHIES, ROOT

TAXI = HIERARCHIES / "taxi5x5.yaml"


def test_train_learns_in_memory_and_its_run_evaluates_and_acts():
    run = hrlkit.train(TAXI, defaults__learner="mb_maxq", training__steps=4000, seed=0)
    assert run.dir is None
    assert run.summary["final_eval_return"] == pytest.approx(7.93)  # the exact optimum of the taxi
    assert run.evaluate()["mean_return"] == pytest.approx(run.summary["final_eval_return"], abs=1e-9)
    assert len(run.metrics) == run.summary["episodes"]
    assert all(isinstance(m["primitive_steps"], int) for m in run.metrics)
    assert {type(m["eval_return"]) for m in run.metrics} <= {float, type(None)}
    # The policy delivers from a start: Root, Get, Navigate(T = R), then a move.
    policy = run.policy
    levels = policy.act((4, 4, 0, 1))
    assert [d.task for d in levels[:3]] == ["Root", "Get", "Navigate"] and levels[2].params == (0,)


def test_a_saved_run_loads_back_the_same(tmp_path):
    saved = hrlkit.train(TAXI, training__steps=3000, results_dir=tmp_path, run_id="r", plots=False)
    again = hrlkit.load_run(tmp_path / "r")
    assert again.dir == tmp_path / "r" and again.summary == saved.summary
    assert again.metrics == saved.metrics
    assert again.evaluate() == saved.evaluate()
    a, b = saved.policy, again.policy
    for s in [(r, c, p, d) for r in range(5) for c in range(5) for p in range(5) for d in range(4) if p != d]:
        a.reset()
        b.reset()
        assert a.act(s) == b.act(s), s


def test_a_dict_trains_like_its_file_and_bad_overrides_say_where():
    doc = yaml.safe_load(TAXI.read_text())
    from_dict = hrlkit.train(doc, training__steps=1500, seed=3)
    from_file = hrlkit.train(TAXI, training__steps=1500, seed=3)
    assert [m["return"] for m in from_dict.metrics] == [m["return"] for m in from_file.metrics]
    with pytest.raises(hrlkit.ConfigError, match="'training' has no parameter 'stpes'|unknown key 'stpes'"):
        hrlkit.train(TAXI, training__stpes=10)


def test_the_python_api_page_runs_as_written(monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    text = (ROOT / "docs" / "python-api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 4
    scope: dict = {"np": np}
    for block in blocks:
        exec(compile(block, "docs/python-api.md", "exec"), scope)
    out = capsys.readouterr().out
    assert "final greedy return 7.93" in out and "True True" in out
