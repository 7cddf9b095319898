"""The package list in pyproject.toml names every Python package folder of the source tree."""

from __future__ import annotations

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = set()
    for name, folder in config["package-dir"].items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join([name, *rel.parts]))
    assert found - listed == set(), f"package folders missing from pyproject.toml: {sorted(found - listed)}"
    # A data-only package (the shipped maps, cars, weights) is a folder of data under a package, no Python.
    dirs = config["package-dir"]
    data = {
        name
        for name in listed - found
        if (folder := ROOT / dirs[".".join(name.split(".")[:2])] / Path(*name.split(".")[2:])).is_dir()
        and not any(folder.glob("*.py"))
        and any(folder.iterdir())
    }
    assert listed - found - data == set(), f"pyproject.toml lists packages with no folder: {sorted(listed - found)}"


def test_an_installed_wheel_runs_the_shipped_hierarchies_by_name_from_another_folder(tmp_path):
    """Not the checkout: a wheel built from it, installed apart, run where no hierarchies/ folder is."""
    import os
    import subprocess
    import sys

    wheel_dir, target, elsewhere = tmp_path / "wheel", tmp_path / "site", tmp_path / "elsewhere"
    elsewhere.mkdir()
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", str(ROOT), "-w", str(wheel_dir)], check=True,
                   capture_output=True, timeout=300)  # fmt: skip
    (wheel,) = wheel_dir.glob("hrlkit-*.whl")
    subprocess.run([*pip, "install", "--no-deps", "--target", str(target), str(wheel)], check=True,
                   capture_output=True, timeout=300)  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(target)}

    def hrlkit(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "hrlkit.cli", *args], cwd=elsewhere, env=env,
                              capture_output=True, text=True, timeout=300)  # fmt: skip

    where = subprocess.run([sys.executable, "-c", "import hrlkit; print(hrlkit.SHIPPED)"], cwd=elsewhere, env=env,
                           capture_output=True, text=True, check=True)  # fmt: skip
    assert where.stdout.strip().startswith(str(target))  # the installed copy, not the checkout
    res = hrlkit("run", "vancouver", "--quiet", "--set", "training.episodes=2", "--set", "training.eval_episodes=2")
    assert res.returncode == 0, res.stderr
    assert (elsewhere / "runs" / "vancouver-seed0" / "files").is_dir()  # its map, car and weights, kept
    res = hrlkit("validate", *sorted(p.stem for p in (ROOT / "hierarchies").glob("*.yaml")))
    assert res.returncode == 0 and res.stdout.count(": ok (") == len(list((ROOT / "hierarchies").glob("*.yaml")))
