"""Run folders and checkpoints.

A run lives in ``<results-dir>/<run-id>/``::

    .hrlkit-run       the marker: this folder is an hrlkit run (``--force`` replaces nothing else)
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

While a process uses a run folder it holds an exclusive lock on the folder
itself (``fcntl.flock`` on the directory: the kernel releases it when the
process ends, however it ends, so a lock is never stale); a second process
that wants the same run is refused before it touches anything. ``--force``
empties the folder rather than replacing it, so the lock holds throughout.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
import os
import pickle
import shutil
from pathlib import Path
from typing import Any

from .errors import CheckpointError, RunError
from .training import LEGACY_METRIC_COLUMNS, METRIC_COLUMNS

CHECKPOINT_MAGIC = b"HRLKIT-CHECKPOINT 1\n"
CHECKPOINT = "checkpoint.ckpt"
POLICY = "policy.pkl"
#: The file that makes a folder an hrlkit run, and its content.
MARKER = ".hrlkit-run"
MARKER_TEXT = "an hrlkit run folder: `hrlkit run --force` may replace it\n"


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
    """One run's folder: creation rules, the lock, metrics appending, checkpoints."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self._lock: int | None = None  # the open lock file while this process holds the run
        #: What opening the folder decided that the user should know (printed by the CLI).
        self.notes: list[str] = []
        #: True when the run continues from a checkpoint (--resume of a run that has one).
        self.resuming = False
        #: The columns metrics.csv is written in (an older run's, when one is resumed).
        self.columns: tuple[str, ...] = METRIC_COLUMNS

    @classmethod
    def open(cls, results_dir: Path, run_id: str, resume: bool, force: bool) -> RunFolder:
        """Lock the run and prepare its folder, refusing (with one line, touching nothing) what would lose work.

        A new run needs an absent or empty folder; ``force`` replaces only a folder
        that holds the run marker; ``resume`` continues from the checkpoint, or
        starts a run that stopped before its first checkpoint from the beginning.
        """
        if not run_id or any(c in run_id for c in "/\\") or run_id in (".", ".."):
            raise RunError(f"invalid run id '{run_id}': use letters, digits, '-', '_' and '.'")
        folder = cls(Path(results_dir) / run_id)
        if folder.root.exists() and not folder.root.is_dir():
            raise RunError(f"{folder.root} is a file, not a run folder: choose another --run-id or --results-dir")
        created = folder._acquire(run_id)
        try:
            folder._prepare(run_id, resume, force)
        except BaseException:
            if created and not any(folder.root.iterdir()):
                folder.root.rmdir()  # leave no trace of a run that did not start (still locked: no one else is in)
            folder.close()
            raise
        return folder

    def _prepare(self, run_id: str, resume: bool, force: bool) -> None:
        root = self.root
        exists = root.exists() and any(root.iterdir())
        marked = is_run(root)
        if exists and not marked:
            raise RunError(
                f"{root} exists and is not an hrlkit run (it has no {MARKER} marker); hrlkit neither writes into "
                f"it nor replaces it: choose another --run-id or --results-dir"
            )
        if resume:
            if not exists:
                raise RunError(f"cannot resume run '{run_id}': {root} does not exist (start it without --resume)")
            if (root / CHECKPOINT).exists():
                self.resuming = True
                return
            self.notes.append(f"run '{run_id}' stopped before its first checkpoint: it starts from the beginning")
        elif exists and not force:
            raise RunError(
                f"run '{run_id}' already exists in {root}: use a new --run-id, "
                f"--resume to continue it, or --force to overwrite it"
            )
        for entry in root.iterdir() if exists else ():  # the folder itself stays: it carries the lock
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
        atomic_write_text(root / MARKER, MARKER_TEXT)

    # -- the lock -------------------------------------------------------------------
    def _acquire(self, run_id: str) -> bool:
        """Lock the run folder (made if absent); True if this call made it."""
        created = not self.root.exists()
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.root, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RunError(
                f"run '{run_id}' ({self.root}) is in use by another hrlkit process: wait for it to end, or use "
                f"another --run-id"
            ) from None
        self._lock = fd
        return created

    def close(self) -> None:
        """Release the run's lock (the end of the process releases it too)."""
        if self._lock is not None:
            fd, self._lock = self._lock, None
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    def __del__(self) -> None:
        self.close()

    # -- files ----------------------------------------------------------------------
    @property
    def metrics_path(self) -> Path:
        return self.root / "metrics.csv"

    def write_json(self, name: str, data: Any) -> None:
        atomic_write_text(self.root / name, json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")

    def write_text(self, name: str, text: str) -> None:
        atomic_write_text(self.root / name, text)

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
                writer.writerow([row[c] for c in self.columns])
            fh.flush()
            os.fsync(fh.fileno())

    def check_metrics(self) -> None:
        """Refuse a metrics.csv that is missing or is not this project's (before anything is changed)."""
        path = self.metrics_path
        if not path.is_file():
            raise CheckpointError(
                f"{path}: error: metrics.csv is missing, so the run cannot be continued; start over with --force"
            )
        try:
            with open(path, newline="", encoding="utf-8") as fh:
                header = next(csv.reader(fh), None)
        except (UnicodeDecodeError, csv.Error) as exc:
            raise CheckpointError(f"{path}: error: metrics.csv is damaged ({exc}); start over with --force") from None
        if header == list(LEGACY_METRIC_COLUMNS):
            self.columns = LEGACY_METRIC_COLUMNS  # a run of hrlkit 0.1 goes on in its own columns
        elif header != list(METRIC_COLUMNS):
            raise CheckpointError(
                f"{path}:1:1: error: metrics.csv does not start with its header "
                f"({','.join(METRIC_COLUMNS)}); start over with --force"
            )

    def truncate_metrics(self, episodes: int) -> None:
        """Keep the header and the rows of the first ``episodes`` episodes (for --resume, after check_metrics)."""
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


def is_run(root: Path) -> bool:
    """Whether a folder is an hrlkit run: it holds the marker, or (a run of hrlkit 0.1.0) a run.json it wrote."""
    if (root / MARKER).is_file():
        return True
    try:
        info = json.loads((root / "run.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(info, dict) and {"source", "run_id", "hrlkit"} <= set(info)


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
