"""Run folders and checkpoints.

A run lives in ``<results-dir>/<run-id>/``::

    run.json          what was run: source file, overrides, seed, hrlkit version
    config.yaml       the resolved configuration (the file after --set)
    metrics.csv       one row per episode (eval_return on evaluation rows)
    summary.json      the final numbers
    checkpoint.ckpt   the latest checkpoint (atomic: temp file, fsync, rename)
    policy.pkl        the learned tables, loadable without the training state
    plots/            learning curves (when matplotlib is installed)

A checkpoint is a short header line, the SHA-256 of the payload, and a
pickled payload. Loading checks both, so a truncated or corrupt file is
refused with a clear message and the previous good one is never
overwritten by a bad write. Checkpoints are pickles: load only your own.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import pickle
import shutil
from pathlib import Path
from typing import Any

from .errors import CheckpointError, RunError
from .training import METRIC_COLUMNS

CHECKPOINT_MAGIC = b"HRLKIT-CHECKPOINT 1\n"
CHECKPOINT = "checkpoint.ckpt"
POLICY = "policy.pkl"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write a file so that readers see the old or the new content, never half."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        # A full disk or an interrupt mid-write: the old file is untouched; leave no half-written temp file.
        tmp.unlink(missing_ok=True)
        raise
    try:
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError:
        pass


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def pack(payload: Any) -> bytes:
    body = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
    return CHECKPOINT_MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body


def unpack(path: Path) -> Any:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"{path}: checkpoint not found") from None
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot read checkpoint: {exc.strerror}") from None
    if not raw.startswith(CHECKPOINT_MAGIC):
        raise CheckpointError(f"{path}: not an hrlkit checkpoint (bad header)")
    rest = raw[len(CHECKPOINT_MAGIC) :]
    digest, sep, body = rest.partition(b"\n")
    if not sep or len(digest) != 64:
        raise CheckpointError(f"{path}: checkpoint is truncated (no checksum line)")
    if hashlib.sha256(body).hexdigest().encode() != digest:
        raise CheckpointError(
            f"{path}: checkpoint is corrupt or truncated (checksum mismatch); the run cannot resume from it"
        )
    try:
        return pickle.loads(body)
    except Exception as exc:  # a valid checksum over an unreadable pickle: a different hrlkit wrote it
        raise CheckpointError(
            f"{path}: checkpoint cannot be read by this hrlkit ({type(exc).__name__}: {exc})"
        ) from None


class RunFolder:
    """One run's folder: creation rules, metrics appending, checkpoints."""

    def __init__(self, root: Path):
        self.root = Path(root)

    @classmethod
    def open(cls, results_dir: Path, run_id: str, resume: bool, force: bool) -> RunFolder:
        if not run_id or any(c in run_id for c in "/\\") or run_id in (".", ".."):
            raise RunError(f"invalid run id '{run_id}': use letters, digits, '-', '_' and '.'")
        folder = cls(Path(results_dir) / run_id)
        exists = folder.root.exists() and any(folder.root.iterdir())
        if resume:
            if not exists:
                raise RunError(
                    f"cannot resume run '{run_id}': {folder.root} does not exist (start it without --resume)"
                )
            if not (folder.root / CHECKPOINT).exists():
                raise RunError(f"cannot resume run '{run_id}': {folder.root} has no checkpoint")
        elif exists:
            if not force:
                raise RunError(
                    f"run '{run_id}' already exists in {folder.root}: use a new --run-id, "
                    f"--resume to continue it, or --force to overwrite it"
                )
            shutil.rmtree(folder.root)
        folder.root.mkdir(parents=True, exist_ok=True)
        return folder

    # -- files ----------------------------------------------------------------------
    @property
    def metrics_path(self) -> Path:
        return self.root / "metrics.csv"

    def write_json(self, name: str, data: Any) -> None:
        atomic_write_text(self.root / name, json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")

    def read_json(self, name: str) -> Any:
        path = self.root / name
        try:
            return json.loads(path.read_text())
        except FileNotFoundError:
            raise RunError(f"{path} not found: is {self.root} a run folder?") from None
        except json.JSONDecodeError as exc:
            raise CheckpointError(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None

    def start_metrics(self) -> None:
        with open(self.metrics_path, "w", newline="") as fh:
            csv.writer(fh).writerow(METRIC_COLUMNS)

    def append_metrics(self, rows: list[dict]) -> None:
        if not rows:
            return
        with open(self.metrics_path, "a", newline="") as fh:
            writer = csv.writer(fh)
            for row in rows:
                writer.writerow([row[c] for c in METRIC_COLUMNS])
            fh.flush()
            os.fsync(fh.fileno())

    def truncate_metrics(self, episodes: int) -> None:
        """Keep the header and the rows of the first ``episodes`` episodes (for --resume)."""
        if not self.metrics_path.exists():
            self.start_metrics()
            return
        with open(self.metrics_path, newline="") as fh:
            rows = list(csv.reader(fh))
        keep = [rows[0]] + [r for r in rows[1:] if r and r[0].isdigit() and int(r[0]) <= episodes]
        buf = io.StringIO()
        csv.writer(buf).writerows(keep)
        atomic_write_text(self.metrics_path, buf.getvalue())

    def read_metrics(self) -> list[dict]:
        with open(self.metrics_path, newline="") as fh:
            return list(csv.DictReader(fh))

    def save_checkpoint(self, payload: dict) -> None:
        atomic_write_bytes(self.root / CHECKPOINT, pack(payload))

    def load_checkpoint(self) -> dict:
        return unpack(self.root / CHECKPOINT)

    def save_policy(self, payload: dict) -> None:
        atomic_write_bytes(self.root / POLICY, pack(payload))

    def load_policy(self) -> dict:
        return unpack(self.root / POLICY)


def _json_default(obj: Any) -> Any:
    try:
        import numpy as np

        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")
