"""One training job: a hierarchy file in, a run folder (or a summary) out.

``train_run`` is what ``hrlkit run`` does, and what experiments call for
each seed. With ``results_dir=None`` nothing is written to disk and the
summary and metrics rows come back in memory.
"""

from __future__ import annotations

import hashlib
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import __version__
from .artifact import LAYOUT, check_stored_files, environment, fingerprint, stored_config
from .errors import CheckpointError, HrlkitError, RunError
from .hierarchy import Hierarchy
from .loader import find_hierarchy, load_hierarchy
from .runs import RunFolder, is_run
from .training import Trainer, evaluate
from .yamlio import dump


def _raw_fingerprint(h: Hierarchy) -> str:
    """The fingerprint of hrlkit 0.1's run folders (the file after --set, as written), still accepted from them."""
    return hashlib.sha256(dump(h.raw).encode()).hexdigest()[:16]


def policy_payload(h: Hierarchy, tasks: Any = None) -> dict:
    """What policy.pkl holds: every learner's state (or only those of ``tasks``), with ``h``'s fingerprint."""
    return {
        "format": "hrlkit-policy",
        "version": 1,
        "hierarchy": h.name,
        "fingerprint": fingerprint(h),
        "learners": {
            n: node.learner.state_dict()
            for n, node in h.nodes.items()
            if node.learner is not None and (tasks is None or n in tasks)
        },
    }


def load_policy_into(h: Hierarchy, payload: Any, source: str) -> None:
    """Put a policy file's learned values into ``h``'s learners, refusing one made for another hierarchy."""
    if not isinstance(payload, dict) or payload.get("format") != "hrlkit-policy":
        raise CheckpointError(f"{source}: error: not an hrlkit policy file")
    made_for = payload.get("fingerprint")
    if made_for is not None and made_for not in (fingerprint(h), _raw_fingerprint(h)):
        raise CheckpointError(
            f"{source}: error: the policy was learned for another hierarchy (fingerprint {made_for}, this one is "
            f"{fingerprint(h)}): use the run folder it came from"
        )
    learners = payload.get("learners")
    if not isinstance(learners, dict):
        raise CheckpointError(f"{source}: error: the policy file has no learners")
    for name, state in learners.items():
        learner = h.nodes[name].learner if name in h.nodes else None
        if learner is None:
            raise CheckpointError(f"{source}: error: the policy has task '{name}', which this hierarchy does not learn")
        _load_learner(learner, state, source, name)


def _load_learner(learner: Any, state: Any, source: str, task: str) -> None:
    try:
        learner.load_state_dict(state)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise CheckpointError(
            f"{source}: error: what it holds for task '{task}' does not fit its learner "
            f"({type(exc).__name__}: {exc}); the file is from another hierarchy or another hrlkit"
        ) from None


def load_run_hierarchy(folder: RunFolder, command: str | None = None) -> Hierarchy:
    """The hierarchy a run folder was trained on, from the folder alone (its config.yaml and kept files).

    ``command``: the plugin command whose folder it must be (:func:`open_command_folder`); None: ``hrlkit
    run``'s. A folder of hrlkit 0.1 (no kept files) is rebuilt from its source file, refused if that was
    edited since.
    """
    info = folder.read_json("run.json")
    where = folder.root / "run.json"
    if not isinstance(info, dict):
        raise CheckpointError(f"{where}: error: run.json must be a JSON object")
    made_by = info.get("command")
    if made_by != command:
        raise RunError(
            f"{folder.root} is a run of `hrlkit {made_by or 'run'}`, not of `hrlkit {command or 'run'}`"
            + ("" if made_by is None else f": `hrlkit replay {folder.root}` draws it")
        )
    if info.get("layout") == LAYOUT:
        check_stored_files(folder.root, info.get("files", {}))
        config = folder.root / "config.yaml"
        if not config.is_file():
            raise CheckpointError(f"{config}: error: the run's configuration is missing from its folder")
        h = load_hierarchy(config)
        if info.get("fingerprint") != fingerprint(h):
            raise RunError(
                f"{config} has been edited since run '{folder.root.name}' was trained, so its policy is not this "
                f"configuration's: restore the file, or train again"
            )
        return h
    if not isinstance(info.get("source"), str):
        raise CheckpointError(f"{where}: error: run.json does not say which hierarchy file was trained ('source')")
    overrides = info.get("overrides", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise CheckpointError(f"{where}: error: run.json's 'overrides' must be a list of KEY=VALUE texts")
    h = load_hierarchy(info["source"], overrides)
    expected = info.get("fingerprint")
    if expected is not None and expected != _raw_fingerprint(h):
        raise RunError(
            f"{info['source']} (with the run's --set options) has changed since run '{folder.root.name}' was "
            f"trained, so its policy is not this file's: restore the file, or train again"
        )
    return h


def open_command_folder(
    run_dir: str | Path,
    command: str,
    h: Hierarchy,
    source: str | Path,
    overrides: list[str],
    force: bool = False,
    **info: Any,
) -> RunFolder:
    """A run folder for a plugin's command (``hrlkit fleet``), made as ``hrlkit run`` makes its own.

    Refused in one line, touching nothing, where it would lose work (a folder that is not an hrlkit run; a
    run without ``force``). Locked until :meth:`RunFolder.close`. It gets run.json (``command``, the
    provenance of ``hrlkit run``'s, and ``info``) and config.yaml with the files it reads, so
    :func:`load_run_hierarchy` with ``command`` rebuilds ``h`` from the folder alone; the command writes
    the rest (its policy with :func:`policy_payload` and :meth:`RunFolder.save_policy`).
    """
    root = Path(run_dir)
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        if not root.is_dir() or not is_run(root):
            raise RunError(
                f"{root} exists and is not an hrlkit run folder; hrlkit neither writes into it nor replaces it: "
                "choose another folder"
            )
        if not force:
            raise RunError(f"{root} holds a run already: choose another folder, or --force to replace it")
    folder = RunFolder.open(root.parent, root.name, resume=False, force=force)
    try:
        config_text, stored = stored_config(h, folder.root)
        folder.write_json(
            "run.json",
            {
                "layout": LAYOUT,
                "command": command,
                "source": str(Path(source).resolve()) if Path(source).exists() else str(source),
                "overrides": list(overrides),
                "run_id": folder.root.name,
                "fingerprint": fingerprint(h),
                "files": stored,
                "hrlkit": __version__,
                "environment": environment(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                **info,
            },
        )
        folder.write_text("config.yaml", config_text)
    except BaseException:
        folder.close()
        raise
    return folder


def train_run(
    path: str | Path,
    overrides: list[str] | None = None,
    results_dir: str | Path | None = "runs",
    run_id: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = False,
    plots: bool = True,
    seed: int | None = None,
    hierarchy: Hierarchy | None = None,
    on_note: Callable[[str], None] | None = None,
    check: bool = False,
) -> dict[str, Any]:
    """Train one hierarchy; return {'summary', 'rows', 'run_dir', 'hierarchy', 'notes'}.

    Everything that can refuse the run (the file, the trainer's own checks, the
    run folder and its lock) does so before a file is written.
    """
    overrides = list(overrides or [])
    if seed is not None:
        overrides.append(f"training.seed={seed}")
    if hierarchy is None:
        path = find_hierarchy(path)  # a shipped hierarchy by name: its file is the provenance
    h = hierarchy or load_hierarchy(path, overrides)
    findings: list[str] = []
    unchecked = ""
    if check:  # the quick form of `hrlkit check`, before anything is written or trained
        from .check import QUICK_SAMPLES, check_abstractions
        from .loader import check_hierarchy

        # On a simulator of its own: random play must not move the one that trains (its counters, its caches).
        probe = check_hierarchy(path, overrides) if hierarchy is None else h
        try:
            findings = [str(f) for f in check_abstractions(probe, QUICK_SAMPLES).findings]
        except HrlkitError as exc:
            # Training meets the same fault, if it does, and names its episode and step in its one error line;
            # if it does not, the summary says that the abstractions went unchecked.
            unchecked = f"hrlkit check could not finish ({exc}); the abstractions are unchecked"
        for line in findings:
            print(line, file=sys.stderr)
        findings += [unchecked] if unchecked else []
    rows: list[dict] = []
    pending: list[dict] = []
    folder: RunFolder | None = None

    def on_row(row: dict) -> None:
        rows.append(row)
        pending.append(row)

    def on_checkpoint(trainer: Trainer) -> None:
        if folder is None:
            return
        folder.append_metrics(pending)
        pending.clear()
        folder.save_checkpoint({**trainer.state_dict(), "fingerprint": fingerprint(h)})

    trainer = Trainer(h, on_row=on_row, on_checkpoint=on_checkpoint)
    if results_dir is not None:
        run_id = run_id or f"{h.name}-seed{h.training.get('seed', 0)}"
        folder = RunFolder.open(Path(results_dir), run_id, resume, force)
        for note in folder.notes:
            if on_note is not None:
                on_note(note)
    try:
        return _train(h, trainer, folder, path, overrides, rows, pending, progress, plots, findings)
    finally:
        if folder is not None:
            folder.close()


def _train(
    h: Hierarchy,
    trainer: Trainer,
    folder: RunFolder | None,
    path: str | Path,
    overrides: list[str],
    rows: list[dict],
    pending: list[dict],
    progress: bool,
    plots: bool,
    findings: list[str],
) -> dict[str, Any]:
    if folder is not None:
        run_id = folder.root.name
        kept = _check_resumable(h, folder, path) if folder.resuming else True
        config_text, stored = stored_config(h, folder.root) if kept else ("", {})
        if not folder.resuming:
            folder.write_json(
                "run.json",
                {
                    "layout": LAYOUT,
                    "source": str(Path(path).resolve()),
                    "overrides": overrides,
                    "run_id": run_id,
                    "fingerprint": fingerprint(h),
                    "files": stored,
                    "hrlkit": __version__,
                    "environment": environment(),
                    "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                },
            )
            folder.start_metrics()
        if kept:  # on --resume: with the budget it may have raised
            folder.write_text("config.yaml", config_text)
    if folder is not None and folder.resuming:
        _resume(trainer, folder)

    bar = None
    if progress:
        from tqdm import tqdm

        total, unit = trainer.total()
        done = trainer.progress.steps if unit == "steps" else trainer.progress.episode
        bar = tqdm(
            total=total, initial=min(done, total), unit=unit[:-1], desc=h.name, mininterval=0.5, dynamic_ncols=True
        )
    try:
        trainer.train(tick=(lambda n: _tick(bar, n, trainer)) if bar else None)
    finally:
        if bar is not None:
            bar.close()
    summary = trainer.summary()
    if findings:  # unsafe abstractions first: they explain a shortfall below
        summary["warnings"] = findings + list(summary.get("warnings", []))
    summary["hierarchy"] = h.name
    summary["seed"] = h.training.get("seed", 0)
    if folder is not None:
        folder.append_metrics(pending)
        pending.clear()
        folder.save_checkpoint({**trainer.state_dict(), "fingerprint": fingerprint(h)})
        folder.save_policy(policy_payload(h))
        for learner in h.learners():  # learners with files of their own (e.g. trained weights)
            written = learner.save_outputs(folder.root)
            if written:
                summary.setdefault("outputs", []).extend(str(p) for p in written)
        folder.write_json("summary.json", summary)
        if plots:
            from .plotting import plot_route, plot_run

            plot_run(folder.root, h)
            plot_route(folder.root, h)
    return {
        "summary": summary,
        "rows": rows,
        "run_dir": folder.root if folder else None,
        "hierarchy": h,
        "notes": list(folder.notes) if folder else [],
    }


def _check_resumable(h: Hierarchy, folder: RunFolder, path: str | Path) -> bool:
    """Refuse to continue a run with anything changed but its training budget; True for a folder that keeps files."""
    info = folder.read_json("run.json")
    run_id = folder.root.name
    if isinstance(info, dict) and info.get("command"):
        raise RunError(f"cannot resume run '{run_id}': it is a run of `hrlkit {info['command']}`, not of `hrlkit run`")
    kept = isinstance(info, dict) and info.get("layout") == LAYOUT
    if kept:
        check_stored_files(folder.root, info.get("files", {}))
        same = info.get("fingerprint") == fingerprint(h)
    else:  # a folder of hrlkit 0.1: its config.yaml is the file after --set, as written
        saved = folder.root / "config.yaml"
        same = not saved.exists() or saved.read_text() == dump(h.raw)
    if not same:
        raise RunError(
            f"cannot resume run '{run_id}': {path} (with these --set options) differs from the run's config.yaml "
            f"in more than its budget (training.steps, training.episodes); restore it, or use --force to start over"
        )
    return kept


def _resume(trainer: Trainer, folder: RunFolder) -> None:
    """Load the checkpoint and cut metrics.csv back to it, after checking both: a damaged folder is left as it is."""
    where = folder.root / "checkpoint.ckpt"
    state = folder.load_checkpoint()
    if not isinstance(state, dict) or not {"progress", "rng", "learners"} <= set(state):
        raise CheckpointError(f"{where}: error: the file holds no trainer state; start over with --force")
    made_for = state.get("fingerprint")
    if made_for is not None and made_for not in (fingerprint(trainer.h), _raw_fingerprint(trainer.h)):
        raise CheckpointError(f"{where}: error: the checkpoint is from another hierarchy; start over with --force")
    folder.check_metrics()
    try:
        trainer.load_state_dict(state)
    except CheckpointError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, IndexError, RunError) as exc:
        raise CheckpointError(
            f"{where}: error: the checkpoint does not fit this hierarchy ({type(exc).__name__}: {exc}); start over "
            f"with --force"
        ) from None
    folder.truncate_metrics(trainer.progress.episode)


def _tick(bar: Any, n: int, trainer: Trainer) -> None:
    bar.update(n)
    last = trainer.progress.last_eval
    if last is not None:
        bar.set_postfix(eval=f"{last:.2f}", refresh=False)


def evaluate_run(run_dir: str | Path, episodes: int | None = None) -> dict[str, Any]:
    """Load a run's hierarchy and learned policy; evaluate it greedily."""
    folder = RunFolder(Path(run_dir))
    h = load_run_hierarchy(folder)
    load_policy_into(h, folder.load_policy(), str(folder.root / "policy.pkl"))
    result = evaluate(h, h.training, episodes=episodes)
    result.pop("routes", None)
    if result.get("optimal_return") is None:  # the optimum of the evaluated starts, else over all of them
        result["optimal_return"] = h.simulator.optimal_return()
    return result
