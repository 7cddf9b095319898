"""`hrlkit check`: Dietterich's abstraction conditions tested on the simulator (issue 15, item 4)."""

from __future__ import annotations

import json

import gymnasium
import pytest
from gymnasium.envs.toy_text.frozen_lake import FrozenLakeEnv

from conftest import HIERARCHIES
from hrlkit.check import check_abstractions, check_file
from hrlkit.cli import main
from hrlkit.loader import load_hierarchy

HOLE = -50.0


class HoleLake(FrozenLakeEnv):
    """FrozenLake 8x8, slippery, where falling into a hole costs −50 (in P, so step() agrees with it)."""

    def __init__(self, **kwargs):
        super().__init__(map_name="8x8", is_slippery=True, **kwargs)
        holes = {i for i, c in enumerate(self.desc.flatten()) if c == b"H"}
        for s, actions in self.P.items():
            for a, outs in actions.items():
                actions[a] = [(p, s2, HOLE if s2 in holes and s not in holes else r, d) for p, s2, r, d in outs]


if "HoleLake8x8-v0" not in gymnasium.registry:
    gymnasium.register("HoleLake8x8-v0", entry_point=HoleLake, max_episode_steps=200)


def _holelake(tmp_path, moves: str):
    text = (HIERARCHIES / "frozenlake8x8.yaml").read_text()
    text = text.replace("env_id: FrozenLake8x8-v1\n    make_kwargs: {is_slippery: true}", "env_id: HoleLake8x8-v0")
    for move in ("Left", "Down", "Right", "Up"):
        text = text.replace(
            f"{move}: {{action: {move}, abstraction: [obs]}}", f"{move}: {{action: {move}, abstraction: {moves}}}"
        )
    path = tmp_path / "holelake.yaml"
    path.write_text(text)
    return path


def test_a_move_abstracted_to_nothing_on_a_lake_with_costly_holes_is_flagged_with_its_line(tmp_path, capsys):
    path = _holelake(tmp_path, "[]")
    assert main(["check", str(path)]) == 1
    out = capsys.readouterr().out.splitlines()
    line = next(n for n, text in enumerate(path.read_text().splitlines(), 1) if text.startswith("  Left:"))
    first = out[0]
    assert (
        first.startswith(f"{path}:{line}:")
        and ": warning: task 'Left' abstraction drops 'obs', but its reward" in first
    )
    assert "(0 vs -16.6667 in states" in first  # a third of the hole's -50: the ice is slippery
    assert out[-1] == f"{path}: 4 warning(s) (exact model, 53 states)"
    # Keeping the square makes the same game safe.
    assert main(["check", str(_holelake(tmp_path, "[obs]"))]) == 0
    assert capsys.readouterr().out.strip().endswith("abstractions ok (exact model, 53 states)")


@pytest.mark.parametrize("name", sorted(p.name for p in HIERARCHIES.glob("*.yaml")))
def test_the_shipped_hierarchies_raise_no_warning(name):
    report = check_file(str(HIERARCHIES / name), samples=2000)  # what hrlkit run checks
    assert report.findings == [], [str(f) for f in report.findings]


def test_the_city_hierarchies_raise_no_warning_on_a_generated_city(tmp_path):
    from hrlkit.plugins.city import write_city

    write_city(tmp_path / "c.yaml", blocks=(4, 3), block_length=(60.0, 300.0), oneway_fraction=0.5, stands=5, seed=2)
    for name in ("vancouver_hop.yaml", "vancouver_hop_flat.yaml", "vancouver.yaml"):
        report = check_file(str(HIERARCHIES / name), [f"simulator.params.map_file={tmp_path / 'c.yaml'}"], samples=2000)
        assert report.states > 100 and report.findings == [], (name, [str(f) for f in report.findings])


@pytest.mark.parametrize(
    "file, change, task, piece",
    [
        ("taxi5x5.yaml", "tasks.Pickup.abstraction=[]", "Pickup", "its reward depends on it (-1 vs -10"),
        (
            "taxi5x5.yaml",
            "tasks.Navigate.abstraction=[taxi_row, taxi_col]",
            "Navigate",
            "drops 'T', but where its child",
        ),
        ("taxi5x5.yaml", "tasks.Get.abstraction=[passenger]", "Get", "where its child 'Pickup' leads depends on it"),
        ("taxi5x5_flat.yaml", "tasks.Root.abstraction=[taxi_row, taxi_col, passenger]", "Root", "child 'Putdown'"),
        ("taxi_gym.yaml", "tasks.Putdown.abstraction=[taxi_at]", "Putdown", "its reward depends on it"),
        ("vancouver_hop.yaml", "tasks.Pickup.abstraction=[]", "Pickup", "(-2500 vs 0 in sampled states"),
        ("vancouver_hop.yaml", "tasks.Navigate.abstraction=[TaxiLoc]", "Navigate", "where its child 'Hop' leads"),
    ],
)
def test_an_unsafe_abstraction_is_named_with_what_it_drops(file, change, task, piece):
    report = check_abstractions(load_hierarchy(HIERARCHIES / file, [change]), samples=5000)
    assert [f.task for f in report.findings] == [task]
    assert piece in report.findings[0].message and str(report.findings[0]).startswith(f"--set {change}: warning: ")


def test_run_says_so_before_training_and_in_its_summary_unless_told_not_to(tmp_path, capsys):
    args = ["run", str(HIERARCHIES / "taxi5x5.yaml"), "--results-dir", str(tmp_path), "--quiet", "--json"]
    args += [
        "--set",
        "tasks.Pickup.abstraction=[]",
        "--set",
        "training.steps=500",
        "--set",
        "training.eval_every_steps=0",
    ]
    assert main(args + ["--run-id", "a"]) == 0
    captured = capsys.readouterr()
    assert "warning: task 'Pickup' abstraction drops" in captured.err.splitlines()[0]
    summary = json.loads(captured.out)  # stdout stays the summary alone
    assert summary["warnings"][0].endswith("keep what the reward reads in the abstraction")
    assert main(args + ["--run-id", "b", "--no-check"]) == 0
    captured = capsys.readouterr()
    assert "abstraction drops" not in captured.err
    assert not any("abstraction drops" in w for w in json.loads(captured.out).get("warnings", []))
