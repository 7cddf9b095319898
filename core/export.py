"""``hrlkit export RUN_DIR``: the greedy hierarchical policy as one JSON file (``docs/export.md``).

The file holds the task graph (children, bindings, domains as value lists),
terminations, derived features and primitive arguments as expressions,
abstractions as variable names, and each learner's tables as they stand;
:mod:`hrlkit.runtime` (standard library only) acts on it exactly as the
training-time greedy policy does. What cannot be written this way is refused
with one line naming it: a component termination or abstraction (plugin
code), a domain other than ``values``/``range``, an expression calling a
simulator function, a hard-coded task, a learner without ``export()``.
"""

from __future__ import annotations

import inspect
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .behaviour import Behaviour
from .errors import RunError
from .expr import set_reads
from .hierarchy import Hierarchy, Node
from .runtime import FORMAT, VERSION


class FunctionTable:
    """A simulator function given by its table (``stand_node(k)``): called like the function, exported as the table.

    ``table`` maps a tuple of whole-number arguments to the value; other
    arguments give ``default``. Arguments are truncated to whole numbers, as
    ``int()`` does. A function of :meth:`hrlkit.Simulator.functions` written
    this way goes into an exported policy; any other callable is refused there.
    """

    def __init__(self, params: Sequence[str], table: Mapping[tuple, Any], default: Any = None):
        self.params = tuple(params)
        self.table = {tuple(int(a) for a in key): value for key, value in table.items()}
        self.default = default
        kind = inspect.Parameter.POSITIONAL_OR_KEYWORD
        self.__signature__ = inspect.Signature([inspect.Parameter(n, kind) for n in self.params])

    def __call__(self, *args: Any) -> Any:
        if len(args) == 1:  # the common case, without building a generator
            return self.table.get((int(args[0]),), self.default)
        return self.table.get(tuple(int(a) for a in args), self.default)

    def export(self) -> dict:
        entries = [[list(k), _plain(v)] for k, v in self.table.items()]
        return {"params": list(self.params), "table": entries, "default": _plain(self.default)}


class DomainTable:
    """A domain given by a table on one state variable (``adjacent_nodes``): f(s, p) -> values, exported as such."""

    def __init__(self, of: str, index: int, table: Mapping[Any, Sequence]):
        self.of, self.index = of, index
        self.table = {key: list(values) for key, values in table.items()}
        set_reads(self, (index,))

    def __call__(self, s: tuple, p: tuple) -> list:
        return self.table.get(s[self.index], [])

    def export(self) -> dict:
        return {"of": self.of, "table": [[_plain(k), _plain(v)] for k, v in self.table.items()]}


def _plain(value: Any) -> Any:
    """Tuples (table keys) as JSON lists; numbers as they are (a NaN or infinity refused)."""
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        raise RunError(f"hrlkit export: a value of the policy is {value}; only finite numbers can be written")
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise RunError(f"hrlkit export: a table key holds {type(value).__name__} {value!r}, which JSON cannot hold")


def table(entries: dict) -> list:
    """A learner's table {(z, key): value} as [[z, key, value], ...] (what the runtime reads back)."""
    return [[_plain(z), _plain(key), _plain(v)] for (z, key), v in entries.items()]


def _expression(h: Hierarchy, text: Any, what: str, used: dict | None = None) -> str:
    """An expression as the file holds it; the simulator functions it calls go into ``used`` as tables."""
    text = ("true" if text else "false") if isinstance(text, bool) else str(text)
    functions = h.simulator.functions() or {}
    for name, fn in functions.items():
        if f"{name}(" in text.replace(" ", ""):
            if not isinstance(fn, FunctionTable):
                raise RunError(
                    f"hrlkit export: {what} calls the simulator's function {name}(), which the exported file cannot "
                    f"carry (a hrlkit.FunctionTable can be); write it as an expression of the state, or a table"
                )
            if used is not None:
                used[name] = fn.export()
    return " ".join(text.split())


def _abstraction(node: Node, value: Any, names: list[str], what: str) -> dict:
    """{state: [...], params: [...]}: hrlkit's order (the listed variables, then the listed parameters)."""
    if value is None:  # no abstraction written: every variable and every parameter
        return {"state": list(names), "params": list(node.params)}
    if not isinstance(value, list):
        raise RunError(f"hrlkit export: {what} is a component ({value.get('name')}); only a list of names is written")
    return {"state": [n for n in value if n not in node.params], "params": [n for n in value if n in node.params]}


def _binding(h: Hierarchy, value: Any, what: str, compiled: Any, used: dict) -> Any:
    if not isinstance(value, dict):
        return _expression(h, value, what, used)
    domain, params = value.get("domain"), value.get("params") or {}
    if domain == "values":
        return {"values": [_plain(v) for v in params["values"]]}
    if domain == "range":
        return {"values": list(range(int(params["low"]), int(params["high"]) + 1))}
    if isinstance(compiled, DomainTable):
        return compiled.export()
    raise RunError(
        f"hrlkit export: {what} ranges over the domain '{domain}', which has no exported form "
        f"(values, range and a hrlkit.DomainTable have)"
    )


def export_policy(h: Hierarchy) -> dict:
    """The exported document of a hierarchy whose learners hold their learned values."""
    from .artifact import fingerprint

    raw_tasks = h.resolved["tasks"]
    derived = h.resolved.get("derived") or {}
    names = list(h.variable_names)  # the simulator's variables, then the derived features
    tasks: dict[str, dict] = {}
    used: dict[str, dict] = {}  # the simulator functions the expressions call, as tables
    for name, node in h.nodes.items():
        spec = raw_tasks[name]
        entry: dict[str, Any] = {"kind": node.kind, "params": list(node.params)}
        if node.doc:
            entry["doc"] = node.doc
        if node.kind == "behaviour":
            behaviour = node.behaviour.export() if isinstance(node.behaviour, Behaviour) else None
            if behaviour is None:
                raise RunError(
                    f"hrlkit export: task '{name}' is hard-coded by '{spec['behaviour'].get('name')}', which has no "
                    f"exported form (constant_action and follow_edge have: Behaviour.export())"
                )
            entry["behaviour"] = behaviour
        if "termination" in spec:
            if isinstance(spec["termination"], dict):
                raise RunError(f"hrlkit export: task '{name}''s termination is a component; only expressions go")
            entry["termination"] = _expression(h, spec["termination"], f"task '{name}''s termination", used)
        entry["abstraction"] = _abstraction(node, spec.get("abstraction"), names, f"task '{name}''s abstraction")
        if node.kind == "primitive":
            entry["action"] = node.action
            if spec.get("args") is not None:
                entry["args"] = [_expression(h, a, f"task '{name}''s args", used) for a in spec["args"]]
        else:
            children = []
            for child_spec, raw in zip(node.children, spec["children"]):
                child = child_spec.node
                bind = raw.get("bind", {}) if isinstance(raw, dict) else {}
                what = f"binding {child.name}({{}}) in '{name}'"
                out: dict[str, Any] = {
                    "task": child.name,
                    "bind_list": [
                        _binding(h, bind[p], what.format(p), child_spec.domain, used) if p in bind else None
                        for p in child.params
                    ],
                }
                if isinstance(raw, dict) and raw.get("abstraction") is not None:
                    out["abstraction"] = _abstraction(
                        node, raw["abstraction"], names, f"a child abstraction of '{name}'"
                    )
                children.append(out)
            entry["children"] = children
        learner = node.learner
        exported = learner.export() if learner is not None else None
        if exported is None and not (learner is None and node.kind == "behaviour"):
            raise RunError(
                f"hrlkit export: task '{name}''s learner '{node.learner_name}' has no exported form yet "
                f"(maxq_q, mb_maxq, q_learning, vnav, primitive_value and return_value have)"
            )
        entry["learner"] = exported or {}
        tasks[name] = entry
    derived_exprs = [
        {"name": n, "expr": _expression(h, derived[n], f"derived feature '{n}'", used)} for n, _ in h.derived
    ]
    return {
        "format": FORMAT,
        "version": VERSION,
        "hierarchy": h.name,
        "fingerprint": fingerprint(h),
        "variables": [v.name for v in h.simulator.variables],
        "functions": used,
        "derived": derived_exprs,
        "root": h.root.name,
        "tasks": tasks,
    }


def export_run(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Export a run folder's policy; the file is ``RUN_DIR/policy.json`` unless ``out`` says where."""
    from .api import load_run

    run = load_run(run_dir)
    document = export_policy(run.hierarchy)
    path = Path(out) if out is not None else Path(run_dir) / "policy.json"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(document, separators=(",", ":")) + "\n")
    tmp.replace(path)
    return path
