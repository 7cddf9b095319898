"""A run folder as a self-contained artifact: the resolved configuration and the files it reads.

A run folder does not need the hierarchy file it was trained from. At the
start of a run it gets

* ``config.yaml`` — the *resolved* configuration (:attr:`Hierarchy.resolved`):
  every component written as ``{name, params}`` with all its parameters,
  defaults and ``--set`` values included;
* ``files/`` — a copy of every file a path parameter names (the map, the car
  preset, Follow weights), stored under its content hash; ``config.yaml``
  points at these copies (``files/vancouver-3f2a9c01b7e4.yaml``);
* ``run.json`` — provenance: the source file and its ``--set`` options, the
  fingerprint, the stored files' hashes, the versions of Python, hrlkit, every
  plugin distribution and the numeric libraries, and the git commit of the
  hrlkit checkout when there is one.

``hrlkit evaluate``, ``hrlkit plot``, :func:`hrlkit.policy.load_policy` and
``--resume`` build the hierarchy from ``config.yaml``; moving or editing the
source changes nothing they do. The :func:`fingerprint` identifies what was
trained: the resolved configuration with each file replaced by its content
hash and without the training budget (``--resume`` may raise it).
"""

from __future__ import annotations

import copy
import hashlib
import importlib.metadata
import platform
import shutil
import subprocess
from pathlib import Path
from typing import Any

from . import __version__
from .errors import CheckpointError
from .hierarchy import Hierarchy
from .yamlio import dump

#: The layout of a run folder whose config.yaml is resolved and whose files are kept (run.json "layout").
LAYOUT = 2
FILES = "files"
#: Training settings that set how long a run trains, not what it learns: --resume may raise them.
BUDGET = ("steps", "episodes")
#: Libraries whose versions a run records beside hrlkit's and its plugins'.
LIBRARIES = ("numpy", "scipy", "gymnasium", "pybullet", "pyyaml", "pluggy", "matplotlib")


def content_hash(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _get(doc: Any, key_path: tuple) -> Any:
    for k in key_path:
        doc = doc[k]
    return doc


def _put(doc: Any, key_path: tuple, value: Any) -> None:
    _get(doc, key_path[:-1])[key_path[-1]] = value


def fingerprint(h: Hierarchy) -> str:
    """What was trained: the resolved configuration, files by content, without the training budget."""
    doc = copy.deepcopy(h.resolved)
    for key_path in h.file_params:
        value = _get(doc, key_path)
        _put(doc, key_path, f"sha256:{content_hash(value)}" if Path(value).is_file() else f"missing:{value}")
    for key in BUDGET:
        doc.get("training", {}).pop(key, None)
    return hashlib.sha256(dump(doc).encode()).hexdigest()[:16]


def stored_config(h: Hierarchy, root: Path) -> tuple[str, dict[str, dict]]:
    """Copy the files ``h`` reads into ``root/files`` (by content); the config.yaml text that points at them.

    Returns the text and {stored path: {"sha256", "from"}}. A file already stored (same content) is not
    copied again; the copies are written before config.yaml refers to them.
    """
    doc = copy.deepcopy(h.resolved)
    stored: dict[str, dict] = {}
    for key_path in h.file_params:
        source = Path(_get(doc, key_path))
        if not source.is_file():
            continue
        digest = content_hash(source)
        name = f"{FILES}/{source.stem}-{digest[:12]}{source.suffix}"
        target = root / name
        if not target.exists():
            target.parent.mkdir(exist_ok=True)
            tmp = target.with_name(target.name + ".tmp")
            shutil.copyfile(source, tmp)
            tmp.replace(target)
        stored[name] = {"sha256": digest, "from": str(source)}
        _put(doc, key_path, name)
    header = (
        f"# The resolved configuration of run '{root.name}' (every parameter, --set values applied; files in\n"
        f"# {FILES}/ by content). hrlkit evaluate, plot, load_policy and --resume read this file.\n"
    )
    return header + dump(doc), stored


def check_stored_files(root: Path, stored: Any) -> None:
    """Refuse a run folder whose kept files are missing or no longer what was trained with."""
    if not isinstance(stored, dict):
        raise CheckpointError(f"{root / 'run.json'}: error: run.json's 'files' must be a mapping")
    for name, entry in stored.items():
        path = root / name
        digest = entry.get("sha256") if isinstance(entry, dict) else None
        if not path.is_file():
            raise CheckpointError(f"{path}: error: a file this run was trained with is missing from its folder")
        if digest != content_hash(path):
            raise CheckpointError(
                f"{path}: error: the file has changed since the run was trained with it (its content hash was "
                f"{str(digest)[:12]}); restore it, or train again"
            )


def environment() -> dict[str, Any]:
    """Python, hrlkit, the numeric libraries and the plugin distributions in use, and hrlkit's git commit."""
    from .registry import get_registry

    def version(dist: str) -> str | None:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    plugins = {
        p["name"]: {"distribution": p.get("distribution"), "version": p.get("version")} for p in get_registry().plugins
    }
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "hrlkit": __version__,
        "libraries": {name: version(name) for name in LIBRARIES},
        "plugins": plugins,
        "git": _git(Path(__file__).resolve().parent),
    }


def _git(folder: Path) -> dict[str, Any] | None:
    """The commit of the checkout ``folder`` is in, and whether it has uncommitted changes; None outside one."""

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=5)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if not commit:
        return None
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status)}
