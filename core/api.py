"""The Python API: train a hierarchy, load a run, evaluate it and drive its policy, in a few lines.

::

    import hrlkit

    run = hrlkit.train("hierarchies/taxi5x5.yaml", training__steps=20_000, seed=1)
    run.summary["final_eval_return"]      # what `hrlkit run` prints
    run.metrics[-1]                       # metrics.csv's rows, as dicts of numbers
    run.evaluate()                        # what `hrlkit evaluate` prints, as a dict
    policy = run.policy                   # hrlkit.policy.HierarchicalPolicy: policy.act(state)

    run = hrlkit.load_run("runs/taxi5x5-seed0")   # a run folder: the same object, read from disk

``train`` takes a hierarchy file or the same document as a dict, and
overrides as keyword arguments whose ``__`` stands for the dot of ``--set``
(``tasks__Root__learner__params__alpha=0.3``). Without ``results_dir``
nothing is written to disk; with it, the run folder is the one ``hrlkit run``
writes. Bad input raises :class:`hrlkit.ConfigError` (every problem, with
its place) or another :class:`hrlkit.HrlkitError`, as the command line
reports them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .hierarchy import Hierarchy
from .policy import HierarchicalPolicy

#: Keyword arguments of :func:`train` that are not overrides.
_OPTIONS = ("results_dir", "run_id", "seed", "resume", "force", "progress", "plots")


class Run:
    """A trained hierarchy with its summary and metrics (from :func:`train` or :func:`load_run`)."""

    def __init__(self, hierarchy: Hierarchy, summary: dict, metrics: list[dict], run_dir: Path | None):
        self.hierarchy = hierarchy
        #: What summary.json holds (and ``hrlkit run`` prints).
        self.summary = summary
        #: One dict per training episode: episode, primitive_steps, sim_seconds, wall_seconds, return,
        #: eval_return (None where no evaluation was made).
        self.metrics = metrics
        #: The run folder, or None for a run kept in memory.
        self.dir = run_dir

    @property
    def policy(self) -> HierarchicalPolicy:
        """The greedy hierarchical policy, ready for a game loop (a new call stack each time)."""
        return HierarchicalPolicy(self.hierarchy)

    def evaluate(self, episodes: int | None = None) -> dict[str, Any]:
        """Evaluate the greedy policy as ``hrlkit evaluate`` does (exactly where the model allows)."""
        from .training import evaluate

        result = evaluate(self.hierarchy, self.hierarchy.training, episodes=episodes)
        result.pop("routes", None)
        if result.get("optimal_return") is None:
            result["optimal_return"] = self.hierarchy.simulator.optimal_return()
        return result

    def metrics_frame(self) -> Any:
        """The metrics as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            from .errors import RunError

            raise RunError(
                "Run.metrics_frame needs pandas (pip install pandas); Run.metrics is the same as dicts"
            ) from None
        return pd.DataFrame(self.metrics)

    def __repr__(self) -> str:
        where = f" in {self.dir}" if self.dir else " (in memory)"
        return (
            f"<hrlkit.Run {self.hierarchy.name}{where}: {self.summary.get('primitive_steps')} steps, "
            f"final greedy return {self.summary.get('final_eval_return')}>"
        )


def train(source: str | Path | Mapping, **kwargs: Any) -> Run:
    """Train a hierarchy (a file, or its document as a dict) and return the :class:`Run`.

    Keyword arguments: ``results_dir`` (write a run folder there; default: none), ``run_id``, ``seed``,
    ``resume``, ``force``, ``progress`` (a progress bar), ``plots``; every other keyword is an override,
    ``__`` for the dot: ``training__steps=5000``.
    """
    from .job import train_run

    options = {k: kwargs.pop(k) for k in _OPTIONS if k in kwargs}
    overrides = override_texts(kwargs)
    if options.get("seed") is not None:
        overrides.append(f"training.seed={int(options['seed'])}")
    h, path = build(source, overrides)
    result = train_run(
        path,
        overrides,
        results_dir=options.get("results_dir"),
        run_id=options.get("run_id"),
        resume=bool(options.get("resume", False)),
        force=bool(options.get("force", False)),
        progress=bool(options.get("progress", False)),
        plots=bool(options.get("plots", True)),
        hierarchy=h,
    )
    return Run(result["hierarchy"], result["summary"], [_row(r) for r in result["rows"]], result["run_dir"])


def override_texts(overrides: Mapping[str, Any]) -> list[str]:
    """Keyword overrides as ``--set`` texts: ``training__steps=5000`` is ``training.steps=5000``."""
    return [f"{key.replace('__', '.')}={json.dumps(value)}" for key, value in overrides.items()]


def build(source: str | Path | Mapping, overrides: list[str], learners: bool = True) -> tuple[Hierarchy, Path]:
    """The hierarchy of a file, a shipped name, a run folder (its config.yaml) or a document given as a dict."""
    from .loader import apply_overrides, build_hierarchy, find_hierarchy, read_hierarchy_file
    from .registry import get_registry
    from .yamlio import dump, loads_marked

    if isinstance(source, Mapping):
        path = Path("<dict>")
        data = loads_marked(dump(dict(source)), str(path))
        if overrides:
            apply_overrides(data, overrides, str(path))
    else:
        path = Path(source)
        if path.is_dir() and (path / "run.json").is_file():
            path = path / "config.yaml"
        path = find_hierarchy(path)
        data = read_hierarchy_file(path, overrides)
    return build_hierarchy(data, path, get_registry(), learners=learners), path


def load_run(run_dir: str | Path) -> Run:
    """A run folder written by ``hrlkit run`` (or :func:`train` with ``results_dir``), from the folder alone."""
    from .job import load_policy_into, load_run_hierarchy
    from .runs import RunFolder

    folder = RunFolder(Path(run_dir))
    h = load_run_hierarchy(folder)
    load_policy_into(h, folder.load_policy(), str(folder.root / "policy.pkl"))
    summary = folder.read_json("summary.json") if (folder.root / "summary.json").exists() else {}
    return Run(h, summary, [_row(r) for r in folder.read_metrics()], folder.root)


def _row(row: Mapping) -> dict:
    """A metrics row with numbers for numbers and None for an empty field."""
    out: dict[str, Any] = {}
    for key, value in row.items():
        if value is None or value == "":
            out[key] = None
        elif isinstance(value, str):
            number = float(value)
            out[key] = int(number) if number.is_integer() and "." not in value and "e" not in value else number
        else:
            out[key] = value
        if isinstance(out[key], float) and math.isnan(out[key]):
            out[key] = None
    return out
