"""Hostile input ends in one line with its position, exit status 2, no traceback (issue 13, items 3, 4, 8, 9).

Each case is a small hierarchy (or an option) that used to validate and then fail, or crash: NaN and infinity
where a number is expected, number literals no float can hold, plugin code that raises what it should not.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path

import pytest

import hrlkit
from conftest import HIERARCHIES
from hrlkit.cli import main
from hrlkit.errors import SimulationError
from hrlkit.loader import load_hierarchy
from hrlkit.registry import build_registry
from hrlkit.training import Trainer

BASE = """format_version: 1
simulator: {name: taxi, params: {max_steps: 50}}
defaults:
  learner: maxq_q
  params: {alpha: 0.5}
training: {episodes: 5, eval_every_steps: 0}
tasks:
  Root:
    children: [North, South]
    termination: passenger == 4
    rewards: [{when: "true", value: 1.0}]
  North: {action: North}
  South: {action: South}
"""

#: (what to replace in BASE, by what; the expected line:column; a piece of the message)
CASES = [
    ("params: {alpha: 0.5}", "params: {alpha: .nan}", "5:19", "parameter 'alpha' must be a finite number, got nan"),
    ("params: {alpha: 0.5}", "params: {alpha: .inf}", "5:19", "must be a finite number, got inf"),
    ("params: {alpha: 0.5}", "params: {alpha: -.inf}", "5:19", "must be a finite number, got -inf"),
    ("params: {alpha: 0.5}", "params: {alpha: 'nan'}", "5:20", "must be a finite number, got nan"),
    (
        "eval_every_steps: 0}",
        "eval_every_steps: 0, optimal_tolerance: .nan}",
        "6:65",
        "'optimal_tolerance' must be a finite",
    ),
    ("eval_every_steps: 0}", "eval_every_steps: 0, gain_tolerance: .inf}", "6:62", "'gain_tolerance' must be a finite"),
    ("value: 1.0}", "value: .nan}", "11:37", "value must be a finite number, got nan"),
    ("value: 1.0}", "value: -.inf}", "11:37", "value must be a finite number, got -inf"),
    ("passenger == 4", "passenger == 1e999", "10:31", "number 1e999 is too large for a float"),
    ("passenger == 4", "passenger == " + "9" * 5000, "10:31", "number literal of 5000 characters (at most 100)"),
    ("passenger == 4", "passenger > -1e400", "10:31", "number 1e400 is too large for a float"),
]


@pytest.mark.parametrize("old,new,at,message", CASES, ids=[c[1][:40] for c in CASES])
def test_a_bad_number_is_refused_at_its_position(tmp_path, capsys, old, new, at, message):
    assert old in BASE
    path = tmp_path / "h.yaml"
    path.write_text(BASE.replace(old, new, 1))
    rc = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    lines = err.splitlines()
    assert any(line.startswith(f"{path}:{at}: error: ") and message in line for line in lines), err


def test_a_bad_number_given_with_set_is_reported_at_the_option(capsys):
    rc = main(["validate", str(HIERARCHIES / "taxi5x5.yaml"), "--set", "defaults.params.alpha=nan"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.splitlines()[0] == (
        "--set defaults.params.alpha=nan: error: task 'Root': learner 'maxq_q' parameter 'alpha' must be a "
        "finite number, got nan"
    )


def _plugin(**hooks) -> types.ModuleType:
    module = types.ModuleType("hostile_plugin")
    for name, fn in hooks.items():
        setattr(module, name, hrlkit.hookimpl(fn))
    return module


def test_a_pseudo_reward_that_turns_nan_at_run_time_is_refused_not_learned():
    def register_rewards():
        return [hrlkit.Component("reward", "nan_reward", lambda ctx: lambda s, p: float("nan"), doc="NaN")]

    registry = build_registry([_plugin(register_rewards=register_rewards)])
    h = load_hierarchy(
        HIERARCHIES / "taxi5x5.yaml", ["tasks.Get.rewards=[{name: nan_reward}]", "training.episodes=20"], registry
    )
    trainer = Trainer(h)
    with pytest.raises(SimulationError) as info:
        trainer.train()
    message = str(info.value)
    assert message.startswith("training episode 1, task 'Get': its pseudo-reward at {taxi_row=")
    assert "is nan; a learner stores no NaN" in message and "(after primitive step " in message
    assert message.endswith("the learners are as they were before episode 1")
    tables = h.nodes["Get"].learner.state_dict()
    assert all(v == v for table in tables.values() for v in table.values())  # no NaN was stored


@pytest.mark.parametrize("raise_", [SystemExit(0), SystemExit("bye"), GeneratorExit(), AttributeError("x")])
def test_whatever_a_plugin_raises_while_building_is_named(tmp_path, capsys, raise_):
    class Boom(hrlkit.Simulator):
        def __init__(self, **settings):
            raise raise_

    def register_simulators():
        return [hrlkit.Component("simulator", "boom", Boom, doc="raises")]

    module = _plugin(register_simulators=register_simulators)
    path = tmp_path / "h.yaml"
    path.write_text("format_version: 1\nsimulator: boom\ntasks:\n  Root: {action: X}\n")
    from hrlkit.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        load_hierarchy(path, registry=build_registry([module]))
    line = str(info.value)
    assert line.startswith(f"{path}:2:12: error: simulator 'boom' could not start: {type(raise_).__name__}")
    assert "raised by plugin 'hostile_plugin'" in line and "\n" not in line


def test_a_plugin_whose_hook_exits_is_named_not_obeyed():
    def register_learners():
        sys.exit(3)

    from hrlkit.errors import PluginError

    with pytest.raises(PluginError, match=r"plugin 'hostile_plugin' \(<in-process>\) failed in register_learners\(\)"):
        build_registry([_plugin(register_learners=register_learners)])


def test_an_unknown_blocked_plugin_is_reported(cli):
    res = cli("validate", str(HIERARCHIES / "taxi5x5.yaml"), env={"HRLKIT_BLOCK_PLUGINS": "citty"})
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.startswith("error: HRLKIT_BLOCK_PLUGINS names 'citty', which is no plugin (did you mean 'city'?)")
    assert res.stderr.count("\n") == 1


def test_blocking_a_world_by_its_name_works(cli):
    res = cli("validate", str(HIERARCHIES / "vancouver_hop.yaml"), env={"HRLKIT_BLOCK_PLUGINS": "city"})
    assert res.returncode == 2 and "unknown simulator 'city_hop'" in res.stderr


def _validate(tmp_path, capsys, text: str, *options: str) -> tuple[int, Path, list[str]]:
    path = tmp_path / "h.yaml"
    path.write_text(text)
    rc = main(["validate", str(path), *options])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, path, err.splitlines()


EXPRESSIONS = [
    # (termination, expected column of the error in the line "    termination: ...", message)
    ("taxi_row + 1", 18, "termination must be true or false (a comparison, and/or/not, or a true/false variable)"),
    ("(" * 60 + "1" + ")" * 60 + " == 1", 18 + 50, "expression nested too deeply (more than 50 levels)"),
    ("0 " + "- " * 60 + "1 == 1", 18 + 104, "expression nested too deeply (more than 50 levels)"),
    ("not " * 60 + "true", 18 + 200, "expression nested too deeply (more than 50 levels)"),
    (" + ".join(["taxi_row"] * 300) + " == 1", 18, "expression too long"),
    ("abs(" * 60 + "1" + ")" * 60 + " == 1", 18 + 203, "expression nested too deeply"),
]


@pytest.mark.parametrize("expression,column,message", EXPRESSIONS, ids=[e[2][:30] + e[0][:8] for e in EXPRESSIONS])
def test_an_expression_beyond_the_limits_is_refused_at_validation(tmp_path, capsys, expression, column, message):
    text = BASE.replace("termination: passenger == 4", f"termination: {expression}")
    rc, path, lines = _validate(tmp_path, capsys, text)
    assert rc == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"{path}:10:") and message in lines[0]
    if message != "expression too long":
        assert lines[0].startswith(f"{path}:10:{column}: ")


def test_a_division_by_zero_at_run_time_ends_the_run_with_one_line(cli, tmp_path):
    res = cli(
        "run",
        str(HIERARCHIES / "taxi5x5.yaml"),
        "--quiet",
        "--results-dir",
        str(tmp_path),
        "--set",
        "tasks.Get.termination=passenger / (taxi_row - taxi_row) == 4",
        "--set",
        "training.episodes=3",
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr and res.stderr.count("\n") == 1
    assert res.stderr.startswith(
        "error: training episode 1, 'passenger / (taxi_row - taxi_row) == 4' divides by zero ("
    )
    assert "after primitive step" in res.stderr and "{taxi_row=" in res.stderr


def test_a_simulator_function_called_with_the_wrong_arguments_is_refused(tmp_path, capsys):
    text = (HIERARCHIES / "vancouver_hop.yaml").read_text()
    assert "stand_node(PassDest)" in text
    map_file = f"simulator.params.map_file={HIERARCHIES / 'maps' / 'vancouver.yaml'}"
    bad = text.replace("stand_node(PassDest)", "'stand_node(PassDest, 2)'", 1)
    rc, path, lines = _validate(tmp_path, capsys, bad, "--set", map_file)
    assert rc == 2 and any("stand_node() does not take 2 argument(s): stand_node(k)" in line for line in lines), lines


def test_an_error_in_a_folded_or_block_scalar_points_at_its_line_and_column(tmp_path, capsys):
    for style in (">", "|"):
        text = BASE.replace(
            "termination: passenger == 4", f"termination: {style}\n      passenger == 4 and\n      destinaton == 2"
        )
        rc, path, lines = _validate(tmp_path, capsys, text)
        assert rc == 2 and lines[0].startswith(
            f"{path}:12:7: error: task 'Root' termination: unknown name 'destinaton' (did you mean 'destination'?)"
        ), lines
    text = BASE.replace("termination: passenger == 4", "termination: passenger == 4 and\n       destinaton == 2")
    rc, path, lines = _validate(tmp_path, capsys, text)
    assert rc == 2 and lines[0].startswith(f"{path}:11:8: error: "), lines


def test_format_version_true_is_not_1(tmp_path, capsys):
    rc, path, lines = _validate(tmp_path, capsys, BASE.replace("format_version: 1", "format_version: true"))
    assert rc == 2 and lines == [
        f"{path}:1:17: error: format_version True is not supported; this hrlkit reads format_version: 1"
    ]


def test_a_very_deep_task_chain_is_refused_not_a_recursion_error(tmp_path, capsys):
    n = 5000
    tasks = "".join(f"  T{i}:\n    children: [T{i + 1}]\n    termination: 'false'\n" for i in range(n))
    text = f"format_version: 1\nsimulator: taxi\ntasks:\n{tasks}  T{n}: {{action: North}}\n"
    rc, path, lines = _validate(tmp_path, capsys, text)
    assert rc == 2 and lines == [
        f"{path}:302:16: error: the task graph is deeper than 100 levels at 'T100' "
        "(T0 -> T1 -> T2 -> ...): a hierarchy that deep cannot run"
    ]


VALUES = [
    # (a --set option, the message)
    ("training.seed=-1", "'training' parameter 'seed' must be >= 0, got -1"),
    ("training.eval_seed=-5", "'training' parameter 'eval_seed' must be >= 0, got -5"),
    ("training.steps=10000000000000000", "'training' parameter 'steps' must be <= 1000000000000"),
    ("training.episodes=0", "'training' parameter 'episodes' must be >= 1, got 0"),
    (
        "tasks.Get.children=[{task: Navigate, bind: {T: {domain: range, params: {low: 3, high: 1}}}}, Pickup]",
        "parameter 'T' of child 'Navigate': the range 3..1 is empty",
    ),
    (
        "tasks.Get.children=[{task: Navigate, bind: {T: {domain: range, params: {low: 0, high: 10000000000}}}}, "
        "Pickup]",
        "the range 0..10000000000 has 10000000001 values; a child ranges over at most 100000",
    ),
    (
        "tasks.Get.children=[{task: Navigate, bind: {T: {domain: values, params: {values: []}}}}, Pickup]",
        "the list of values is empty",
    ),
    (
        "tasks.Get.children=[{task: Navigate, bind: {T: {domain: values, params: {values: [[1], 2]}}}}, Pickup]",
        "a value of a domain must be a number, true/false or text, got a list",
    ),
]


@pytest.mark.parametrize("option,message", VALUES, ids=[v[0][:40] for v in VALUES])
def test_a_value_that_would_fail_later_is_refused_at_its_option(capsys, option, message):
    rc = main(["validate", str(HIERARCHIES / "taxi5x5.yaml"), "--set", option])
    lines = capsys.readouterr().err.splitlines()
    assert rc == 2 and lines and all(line.startswith(f"--set {option}: error: ") for line in lines), lines
    assert message in lines[0]


def test_a_negative_seed_on_the_command_line_is_refused(cli, tmp_path):
    res = cli("run", str(HIERARCHIES / "taxi5x5.yaml"), "--seed", "-3", "--results-dir", str(tmp_path))
    assert res.returncode == 2 and res.stderr == "error: --seed must be 0 or more, got -3\n"
    assert list(tmp_path.iterdir()) == []


def test_a_relative_path_given_with_set_is_read_from_the_hierarchys_folder(tmp_path, capsys, monkeypatch):
    """A line copied from the file to --set means the same; a file only where you are is named in one line."""
    folder = tmp_path / "game"
    (folder / "maps").mkdir(parents=True)
    text = (HIERARCHIES / "vancouver_hop.yaml").read_text().replace("map_file: maps/", "map_file: ./maps/")
    (folder / "maps" / "vancouver.yaml").write_text((HIERARCHIES / "maps" / "vancouver.yaml").read_text())
    (folder / "h.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    h = load_hierarchy(folder / "h.yaml", ["simulator.params.map_file=maps/vancouver.yaml"])
    assert h.resolved["simulator"]["params"]["map_file"] == str((folder / "maps" / "vancouver.yaml").resolve())
    (tmp_path / "mine.yaml").write_text((HIERARCHIES / "maps" / "vancouver.yaml").read_text())
    rc = main(["validate", str(folder / "h.yaml"), "--set", "simulator.params.map_file=mine.yaml"])
    lines = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(lines) == 1, lines
    assert "a relative path given with --set is read from the hierarchy's folder" in lines[0]
    assert f"give {(tmp_path / 'mine.yaml').resolve()}" in lines[0]
