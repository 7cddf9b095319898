"""Shared fixtures: paths, and running the real CLI as a user would."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HIERARCHIES = ROOT / "hierarchies"
DATA = Path(__file__).resolve().parent / "data"


def hrlkit_cli(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 600):
    """Run `hrlkit ARGS...` in a subprocess; return the CompletedProcess."""
    full_env = dict(os.environ)
    full_env.pop("HRLKIT_TRACEBACK", None)
    if env:
        full_env.update(env)
    return subprocess.run(
        [sys.executable, "-m", "hrlkit.cli", *args],
        cwd=cwd or ROOT,
        env=full_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture
def cli():
    return hrlkit_cli
