"""The guides are true: their examples run, the reference matches the declarations, the example
plugin package installs and learns."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

from conftest import ROOT
from hrlkit.job import train_run
from hrlkit.loader import build_hierarchy
from hrlkit.reference import reference_markdown
from hrlkit.registry import build_registry, get_registry
from hrlkit.yamlio import loads_marked

DOCS = ROOT / "docs"
EXAMPLE = ROOT / "examples" / "hrlkit-corridor"
CORRIDOR_YAML = EXAMPLE / "hrlkit_corridor" / "corridor.yaml"


def _blocks(page: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", (DOCS / page).read_text(), re.S)


def _excerpt_source(block: str) -> Path | None:
    """A block whose first line is a comment naming a file of the repository is an excerpt of it."""
    first = block.splitlines()[0]
    m = re.match(r"^# (examples/\S+)$", first)
    return ROOT / m.group(1) if m else None


# -- the reference ---------------------------------------------------------------------


def test_reference_is_up_to_date():
    expected = reference_markdown(build_registry())
    actual = (DOCS / "reference.md").read_text()
    assert actual == expected, "docs/reference.md is out of date: run python tools/gen_reference.py"


def test_reference_documents_every_builtin_parameter():
    text = (DOCS / "reference.md").read_text()
    reg = get_registry()
    for kind in ("simulator", "learner"):
        for comp in reg.components(kind):
            if comp.distribution != "hrlkit":
                continue
            section = text.split(f"### `{comp.name}`", 1)[1].split("\n### ", 1)[0]
            for p in comp.params:
                assert f"| `{p.name}` |" in section, (comp.name, p.name)


# -- the designer's guide -----------------------------------------------------------------


def _walk(node):
    if isinstance(node, dict):
        for k, v in node.items():
            yield k, v
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)


def test_designer_guide_yaml_examples_validate():
    reg = get_registry()
    blocks = _blocks("designer-guide.md", "yaml")
    assert blocks
    whole = 0
    for i, text in enumerate(blocks):
        data = loads_marked(text, f"designer-guide.md yaml block {i + 1}")
        if isinstance(data, dict) and "format_version" in data:
            build_hierarchy(data, ROOT / "hierarchies" / "guide.yaml", reg)  # raises ConfigError if wrong
            whole += 1
        else:
            # A fragment: every component it names is registered.
            for key, value in _walk(data):
                if key == "domain":
                    assert reg.find("domain", value) is not None, value
    assert whole >= 1


def test_designer_guide_commands_name_real_options(cli):
    text = (DOCS / "designer-guide.md").read_text()
    for option in ("--grid", "--executor", "--address", "--set", "--resume", "--force", "--dot"):
        assert option in text
    res = cli("sweep", "--help")
    assert res.returncode == 0 and "--grid" in res.stdout and "--executor" in res.stdout


# -- the plugin author's guide ------------------------------------------------------------------


def test_plugin_guide_one_file_plugin_runs():
    code = next(b for b in _blocks("plugin-guide.md", "python") if _excerpt_source(b) is None)
    module = types.ModuleType("guide_plugin")
    sys.modules["guide_plugin"] = module  # as importing a file would (dataclasses look it up)
    try:
        exec(compile(code, "plugin-guide.md", "exec"), module.__dict__)
    finally:
        del sys.modules["guide_plugin"]
    reg = build_registry([module])
    yaml_text = next(b for b in _blocks("plugin-guide.md", "yaml") if "simulator: {name: guess" in b)
    h = build_hierarchy(loads_marked(yaml_text, "plugin-guide.md"), ROOT / "guide.yaml", reg)
    result = train_run(None, results_dir=None, hierarchy=h)
    assert result["summary"]["final_eval_return"] == 1.0  # it learned that side 0 wins
    assert h.nodes["Root"].learner.Q[((False,), (0,))] > h.nodes["Root"].learner.Q.get(((False,), (1,)), 0.0)


def test_plugin_guide_excerpts_are_the_example_package():
    n = 0
    for lang in ("python", "yaml", "toml"):
        for block in _blocks("plugin-guide.md", lang):
            source = _excerpt_source(block)
            if source is None:
                continue
            body = block.splitlines()[1:]
            lines = source.read_text().splitlines()
            assert any(lines[i : i + len(body)] == body for i in range(len(lines))), f"{source}: {body[:3]}"
            n += 1
    assert n >= 5


@pytest.fixture(scope="module")
def corridor_installed():
    from hrlkit.registry import reset_registry

    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", str(EXAMPLE)]
    subprocess.run(pip, check=True, capture_output=True)
    reset_registry()  # the next get_registry() finds the new entry point
    yield
    subprocess.run(
        [sys.executable, "-m", "pip", "uninstall", "--quiet", "-y", "hrlkit-corridor"], check=True, capture_output=True
    )
    reset_registry()


def _main(capsys, *args):
    from hrlkit.cli import main

    rc = main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_example_package_installs_and_learns(corridor_installed, cli, capsys, tmp_path):
    res = cli("plugins", "--json")  # a fresh process, as a user would see it
    assert res.returncode == 0, res.stderr
    listing = {p["name"]: p for p in json.loads(res.stdout)}
    assert listing["corridor"]["distribution"] == "hrlkit-corridor" and listing["corridor"]["version"] == "1.1.0"
    assert {"simulator:corridor", "learner:sarsa", "termination:at_cell"} <= set(listing["corridor"]["components"])
    rc, out, _ = _main(capsys, "validate", str(CORRIDOR_YAML))
    assert rc == 0 and "ok (8 tasks, 4 composite, simulator 'corridor')" in out
    rc, out, err = _main(capsys, "run", str(CORRIDOR_YAML), "--results-dir", str(tmp_path), "--quiet", "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["final_eval_return"] == pytest.approx(summary["optimal_return"])  # optimal from all 56 starts
    assert summary["optimal_return"] == pytest.approx(12.5)
    # A misspelt parameter of the plugin's termination is reported at its line, with a suggestion.
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        CORRIDOR_YAML.read_text().replace("params: {variable: pos, target: T}", "params: {variable: pos, targt: T}")
    )
    rc, _, err = _main(capsys, "validate", str(bad))
    assert rc == 2 and "has no parameter 'targt' (did you mean 'target'?)" in err
    assert re.match(rf"{re.escape(str(bad))}:\d+:\d+: error: ", err)


def test_example_package_does_what_a_builtin_world_does(corridor_installed, cli, tmp_path):
    """A command of its own, a behaviour that finds its policy through ctx.registry, a declared batch capability."""
    res = cli("plugins", "--json")
    components = set({p["name"]: p for p in json.loads(res.stdout)}["corridor"]["components"])
    assert {"command:corridor", "policy:pd", "task:push", "simulator:slide"} <= components
    res = cli("corridor", "--length", "5", "--key", "2")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["|A . K . D|  optimal return 15", "over all 20 starts: 15"]
    res = cli("corridor", "--length", "5", "--key", "9")
    assert res.returncode == 2 and res.stderr == "error: --key must be 0..3, got 9\n"
    # hrlkit's own policy search trains the plugin's behaviour and policy, evaluating whole batches of
    # candidates through the plugin's Slide.run_batch; the final evaluation runs the best weights through
    # the executor, episode by episode, and gives the same value.
    from hrlkit.loader import load_hierarchy
    from hrlkit.training import Trainer, evaluate

    h = load_hierarchy(EXAMPLE / "hrlkit_corridor" / "slide.yaml")
    untrained = evaluate(h, h.training)["mean_return"]
    trainer = Trainer(h)
    trainer.train()
    summary = trainer.summary()
    assert h.simulator.batches > 0 and summary["search"]["evaluations"] == 12
    assert summary["final_evaluation"]["mean_return"] == pytest.approx(summary["search"]["best_value"], rel=1e-12)
    assert summary["final_evaluation"]["mean_return"] > untrained + 0.5
    assert summary["goal_met"] is True  # every puck stops on its mark


# -- the architecture page ------------------------------------------------------------------


def test_architecture_page_names_real_modules():
    text = (DOCS / "architecture.md").read_text()
    assert "```mermaid" in text
    for path in set(re.findall(r"`((?:core|plugins|tools|benchmarks)/[\w/]+\.py)`", text)):
        assert (ROOT / path).exists(), path
    for name in ("registry", "hierarchy", "executor", "training", "runs", "parallel"):
        assert f"core/{name}.py" in text


def test_docs_and_code_cite_only_files_that_exist():
    """STYLE.md: docs and code cite only files that exist in the repository (placeholders in capitals aside)."""
    pattern = re.compile(
        r"\b(?:core|plugins|tests|benchmarks|tools|examples|hierarchies|docs)/[\w./-]+\.(?:py|yaml|json|md|toml)"
    )
    sources = [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "pyproject.toml", *DOCS.glob("*.md")]
    sources += [*(ROOT / "core").rglob("*.py"), *(ROOT / "plugins").rglob("*.py")]
    missing = set()
    for source in sources:
        for cited in pattern.findall(source.read_text()):
            if not re.search(r"/[A-Z]+\.", cited) and not (ROOT / cited).exists():
                missing.add(f"{source.relative_to(ROOT)}: {cited}")
    assert missing == set()
