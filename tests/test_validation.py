"""Broken hierarchy files are rejected with FILE:LINE:COL, every problem at once, exit status 2."""

from __future__ import annotations

import pytest

from conftest import DATA, HIERARCHIES
from hrlkit.errors import ConfigError
from hrlkit.loader import load_hierarchy

BROKEN = DATA / "broken"

# file -> the exact "LINE:COL: error: message" prefixes it must produce (all of them, in order).
EXPECTED = {
    "unknown_key.yaml": ["6:5: error: unknown key 'terminaton' in task 'Root' (did you mean 'termination'?)"],
    "wrong_type.yaml": ["4:10: error: 'training' parameter 'steps' must be int, got str"],
    "unknown_plugin.yaml": ["2:12: error: unknown simulator 'taxy' (did you mean 'taxi'?)"],
    "unknown_learner.yaml": ["7:14: error: unknown learner 'maxq_qq' (did you mean 'maxq_q'?)"],
    "unknown_child.yaml": ["8:16: error: task 'Get' lists unknown child 'Pikup' (did you mean 'Pickup'?)"],
    "cycle.yaml": ["11:16: error: cycle in the task graph: A -> B -> A"],
    "unknown_variable.yaml": ["5:43: error: binding Navigate(T): unknown name 'pasenger' (did you mean 'passenger'?)"],
    "bad_abstraction.yaml": [
        "7:29: error: task 'Root' abstraction names unknown variable 'taxi_column' (did you mean 'taxi_col'?)"
    ],
    "primitive_children.yaml": ["9:5: error: primitive task 'North' (it has an action) cannot have 'children'"],
    "bad_expression.yaml": ["6:32: error: task 'Root' termination: unexpected '=='"],
    "unbound_param.yaml": ["5:16: error: task 'Root' calls 'Navigate' without binding its parameter 'T'"],
    "unknown_action.yaml": ["7:16: error: task 'Up': the simulator has no action 'Up'"],
    "bad_learner_param.yaml": [
        "7:45: error: task 'Root': learner 'maxq_q' parameter 'alpha' must be <= 1.0",
        "7:50: error: task 'Root': learner 'maxq_q' has no parameter 'gama' (did you mean 'gamma'?)",
    ],
    "no_version.yaml": ["1:1: error: missing 'format_version'"],
    "invalid_yaml.yaml": ["6:16: error: invalid YAML"],
    "many_problems.yaml": [
        "5:21: error: task 'Root' lists unknown child 'Norht' (did you mean 'North'?)",
        "6:31: error: task 'Root' termination: unknown name 'destinaton'",
        "7:29: error: task 'Root' abstraction names unknown variable 'nope'",
        "11:5: error: unknown key 'colour' in task 'Get'",
    ],
}


def _errors(path):
    with pytest.raises(ConfigError) as info:
        load_hierarchy(path)
    return [str(d) for d in info.value.diagnostics]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_broken_file_reports_exact_positions(name):
    path = BROKEN / name
    errors = _errors(path)
    for expected in EXPECTED[name]:
        assert any(e.startswith(f"{path}:{expected}") for e in errors), (expected, errors)


def test_every_broken_file_has_an_expectation():
    assert sorted(p.name for p in BROKEN.glob("*.yaml")) == sorted(EXPECTED)


def test_all_problems_are_reported_together():
    assert len(_errors(BROKEN / "many_problems.yaml")) == 4


def test_cli_validate_exit_status_and_no_traceback(cli):
    res = cli("validate", str(BROKEN / "cycle.yaml"), str(HIERARCHIES / "taxi5x5.yaml"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert f"{BROKEN / 'cycle.yaml'}:11:16: error: cycle in the task graph" in res.stderr
    assert "taxi5x5.yaml: ok" in res.stdout


def test_traceback_only_on_request(cli):
    res = cli(
        "run",
        str(BROKEN / "unknown_child.yaml"),
        "--results-dir",
        "/nonexistent-never-made",
        env={"HRLKIT_TRACEBACK": "1"},
    )
    assert res.returncode == 2 and "Traceback" in res.stderr


def test_missing_file_is_one_line(cli, tmp_path):
    res = cli("validate", str(tmp_path / "nope.yaml"))
    assert res.returncode == 2
    assert res.stderr.strip() == f"{tmp_path / 'nope.yaml'}: error: file not found"


def test_binary_junk_is_rejected(tmp_path, cli):
    bad = tmp_path / "junk.yaml"
    bad.write_bytes(b"\x00\xff\xfe garbage")
    res = cli("validate", str(bad))
    assert res.returncode == 2 and "error:" in res.stderr and "Traceback" not in res.stderr


def test_yaml_is_never_evaluated_as_python(tmp_path):
    bad = tmp_path / "evil.yaml"
    bad.write_text("format_version: 1\nsimulator: !!python/object/apply:os.system ['echo hacked']\ntasks: {}\n")
    errors = _errors(bad)
    assert any("invalid YAML" in e for e in errors)


def test_set_override_unknown_key_is_rejected():
    with pytest.raises(ConfigError) as info:
        load_hierarchy(HIERARCHIES / "taxi5x5.yaml", ["training.stepz=5"])
    text = str(info.value)
    assert "--set training.stepz=5: error: unknown key 'stepz' in 'training' (did you mean 'steps'?)" in text


def test_set_override_changes_values():
    h = load_hierarchy(HIERARCHIES / "taxi5x5.yaml", ["training.steps=123", "tasks.Root.learner.params.alpha=0.25"])
    assert h.training["steps"] == 123
    assert h.nodes["Root"].learner.alpha == 0.25
    assert h.nodes["Get"].learner.alpha == 0.5  # the hierarchy-wide default still applies elsewhere


@pytest.mark.parametrize("path", sorted(HIERARCHIES.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_hierarchies_validate(path):
    load_hierarchy(path)
