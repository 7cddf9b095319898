"""The plugin system: built-ins, a pip-installed third-party plugin, blocking, bad plugins."""

from __future__ import annotations

import json
import subprocess
import sys
import types

import pytest

import hrlkit
from conftest import ROOT
from hrlkit.errors import PluginError
from hrlkit.registry import build_registry

PLUGIN_DIR = ROOT / "tests" / "thirdparty_plugin"

GUESS_YAML = """\
format_version: 1
simulator: {name: coinflip, params: {side: 1}}
training: {episodes: 20, eval_every_steps: 0}
tasks:
  Root:
    children: [Tails, Heads]
    termination: done
    learner: {name: q_learning, params: {alpha: 0.5, epsilon: 0.2}}
  Heads: {action: Heads, abstraction: []}
  Tails: {action: Tails, abstraction: []}
"""


@pytest.fixture(scope="module")
def installed_plugin():
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", str(PLUGIN_DIR)]
    subprocess.run(pip, check=True, capture_output=True)
    yield
    subprocess.run(
        [sys.executable, "-m", "pip", "uninstall", "--quiet", "-y", "hrlkit-coinflip"], check=True, capture_output=True
    )


def test_builtins_are_registered_with_declared_params():
    reg = build_registry()
    assert {"taxi", "gymnasium"} <= set(reg.names("simulator"))
    assert {"q_learning", "maxq_q", "primitive_value", "return_value"} <= set(reg.names("learner"))
    maxq = reg.get("learner", "maxq_q")
    names = {p.name: p for p in maxq.params}
    assert names["alpha"].type == "float" and names["gamma"].doc


def test_third_party_plugin_is_listed_and_usable(installed_plugin, cli, tmp_path):
    res = cli("plugins", "--json")
    assert res.returncode == 0, res.stderr
    listing = {p["name"]: p for p in json.loads(res.stdout)}
    assert listing["coinflip"]["distribution"] == "hrlkit-coinflip"
    assert listing["coinflip"]["version"] == "0.2.0"
    assert "simulator:coinflip" in listing["coinflip"]["components"]
    f = tmp_path / "guess.yaml"
    f.write_text(GUESS_YAML)
    res = cli("run", str(f), "--results-dir", str(tmp_path / "runs"), "--quiet", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["final_eval_return"] == 1.0  # Q-learning found the winning side


def test_blocked_plugin_is_not_loaded(installed_plugin, cli, tmp_path):
    f = tmp_path / "guess.yaml"
    f.write_text(GUESS_YAML)
    res = cli("validate", str(f), env={"HRLKIT_BLOCK_PLUGINS": "coinflip"})
    assert res.returncode == 2
    assert "unknown simulator 'coinflip'" in res.stderr


def _plugin(**hooks):
    mod = types.ModuleType("badplugin")
    for name, fn in hooks.items():
        setattr(mod, name, hrlkit.hookimpl(fn))
    return mod


def test_duplicate_name_names_both_plugins():
    def register_simulators():
        return [hrlkit.Component("simulator", "taxi", object)]

    with pytest.raises(PluginError) as info:
        build_registry([_plugin(register_simulators=register_simulators)])
    assert "registers simulator 'taxi', already registered by plugin 'hrlkit.plugins.taxi.plugin'" in str(info.value)


def test_misspelled_hook_fails_loudly():
    def register_simulator():  # missing the s
        return []

    with pytest.raises(PluginError) as info:
        build_registry([_plugin(register_simulator=register_simulator)])
    assert "badplugin" in str(info.value) and "register_simulator" in str(info.value)


def test_component_of_the_wrong_kind_is_refused():
    def register_learners():
        return [hrlkit.Component("simulator", "oops", object)]

    with pytest.raises(PluginError, match="it belongs in register_simulators"):
        build_registry([_plugin(register_learners=register_learners)])


def test_the_guides_test_recipe_works_with_the_plugin_installed_or_not(installed_plugin, tmp_path):
    """build_registry([module]) of a plugin that is also installed registers it once (docs/plugin-guide.md)."""
    import importlib

    module = importlib.import_module("hrlkit_coinflip")
    reg = build_registry([module])
    assert [p["name"] for p in reg.plugins].count("coinflip") == 1
    assert "coinflip" in reg.names("simulator")
