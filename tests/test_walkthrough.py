"""The designer guide's walkthrough, run as written: from `hrlkit init` to an exported policy in a game loop."""

from __future__ import annotations

import re
import shlex

from conftest import ROOT
from hrlkit.cli import main


def test_the_walkthrough_runs_as_written(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "designer-guide.md").read_text().split("## Your own game")[1].split("\n## ")[0]
    commands = re.search(r"```bash\n(.*?)```", text, re.S).group(1).strip().splitlines()
    loop = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(commands) == 5 and len(loop.strip().splitlines()) <= 13
    monkeypatch.chdir(tmp_path)
    for line in commands:
        words = shlex.split(line)
        assert words[0] == "hrlkit" and main(words[1:]) == 0, line
    out = capsys.readouterr().out
    assert "lake.yaml: abstractions ok (exact model" in out and "wrote lake.policy.json" in out
    exec(compile(loop, "docs/designer-guide.md", "exec"), {})
    assert capsys.readouterr().out.strip() == "reward 1"  # the goal (gymnasium rewards it with the int 1)
