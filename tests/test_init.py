"""`hrlkit init`: every template validates, passes `hrlkit check` and trains to its optimum (issue 15, item 6)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hrlkit.cli import main


def _summary(capsys, *args: str) -> dict:
    assert main([*args, "--quiet", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("template", ["gym"])  # gym-waypoints: tests/test_walkthrough.py, the guide's walkthrough
def test_a_gymnasium_template_is_safe_and_learns_its_game(tmp_path, capsys, template):
    assert main(["init", template, str(tmp_path / "game"), "--name", "lake"]) == 0
    assert capsys.readouterr().out == f"wrote {tmp_path / 'game' / 'lake.yaml'}\n"
    game = str(tmp_path / "game" / "lake.yaml")
    assert main(["check", game]) == 0 and "abstractions ok (exact model" in capsys.readouterr().out
    summary = _summary(capsys, "run", game, "--results-dir", str(tmp_path / "runs"))
    assert summary["steps_to_optimal"] is not None and summary["final_eval_return"] == pytest.approx(1.0)


def test_init_writes_only_into_a_new_folder_and_names_its_templates(tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me\n")
    assert main(["init", "gym", str(tmp_path / "mine")]) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me\n" and len(
        list((tmp_path / "mine").iterdir())
    ) == 1
    assert main(["init", "plugn", str(tmp_path / "x")]) == 2
    assert "unknown template 'plugn' (did you mean 'plugin'?)" in capsys.readouterr().err


@pytest.fixture
def plugin_package(tmp_path):
    folder = tmp_path / "pkg"
    assert main(["init", "plugin", str(folder), "--name", "hrlkit-walkgame"]) == 0
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "--no-deps", "--no-build-isolation", str(folder)], check=True, capture_output=True)
    yield folder
    subprocess.run([*pip, "uninstall", "-y", "hrlkit-walkgame"], check=True, capture_output=True)


def test_a_plugin_package_from_init_installs_registers_and_trains(plugin_package, tmp_path, cli):
    listing = {p["name"]: p for p in json.loads(cli("plugins", "--json").stdout)}
    assert listing["hrlkit_walkgame"]["distribution"] == "hrlkit-walkgame"
    assert "simulator:walk" in listing["hrlkit_walkgame"]["components"]
    game = plugin_package / "hrlkit_walkgame" / "walk.yaml"
    assert cli("check", str(game)).returncode == 0
    res = cli("run", str(game), "--results-dir", str(tmp_path / "runs"), "--quiet", "--json")
    summary = json.loads(res.stdout)
    assert summary["final_eval_return"] == pytest.approx(summary["optimal_return"]) == pytest.approx(7.0)
    # The package's own test passes, run as its author would.
    test = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
                          cwd=plugin_package, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert test.returncode == 0 and "1 passed" in test.stdout, test.stdout + test.stderr
