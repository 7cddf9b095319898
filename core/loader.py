"""The hierarchy file's loader and validator.

``load_hierarchy(path, overrides)`` reads a hierarchy file, applies ``--set``
overrides and checks everything, collecting every problem before it reports
(:class:`~hrlkit.errors.ConfigError`, one line per problem). Checking builds
the simulator (whose constructor is cheap: see
:class:`~hrlkit.simulator.Simulator`), compiles every expression and builds
the hard-coded tasks' behaviours; it constructs no learner
(:func:`check_hierarchy`, what ``hrlkit validate`` runs: a learner's own
checks come from its component's ``check``). :func:`load_hierarchy` then
builds the learners and returns a :class:`~hrlkit.hierarchy.Hierarchy` ready
for the executor.

The file format (``format_version: 1``) is described for designers in
docs/designer-guide.md; :data:`TOP_KEYS` and :data:`TASK_KEYS` below are the
single list of allowed keys.
"""

from __future__ import annotations

import math
import os
import traceback
from pathlib import Path
from typing import Any

import yaml

from .components import Component, resolve_params
from .errors import ConfigError, Diagnostic, HrlkitError, Location, allowed, did_you_mean, type_name
from .expr import Compiled, ExprError, Slot, carry_reads, compile_expr, kind_of, set_reads
from .hierarchy import BuildContext, ChildSpec, Hierarchy, Node, identity_abstraction, variables_abstraction
from .registry import Registry, get_registry
from .settings import TRAINING_PARAMS
from .simulator import Simulator
from .yamlio import MarkedDict, MarkedList, load_marked, one_line, position_in, where

FORMAT_VERSION = 1

TOP_KEYS = {
    "format_version": "the file format version (1)",
    "name": "a name for this hierarchy",
    "description": "free text",
    "simulator": "the simulator: a registered name, or {name, params}",
    "derived": "extra state features: {name: expression over state variables}",
    "defaults": "learner defaults: {learner: name, params: {...}} applied to every task",
    "training": "training settings (budget, seed, evaluation cadence)",
    "tasks": "the tasks, by name",
    "root": "the task an episode starts in (default: the first task)",
}

TASK_KEYS = {
    "doc": "what the task does",
    "params": "the task's parameters, e.g. [T]",
    "children": "the child tasks, each a name or {task, bind, abstraction}",
    "action": "primitive tasks: the simulator action they perform",
    "args": "primitive tasks: expressions giving the action's arguments",
    "termination": "the termination predicate T_i (an expression, or {name, params})",
    "abstraction": "the state abstraction Z_i (a list of names, or {name, params})",
    "rewards": "pseudo-rewards on termination: a list of {when, value} or {name, params}",
    "learner": "the learner of this task: a name, or {name, params}",
    "behaviour": "hard-coded or policy-driven task type: {name, params}",
}

CHILD_KEYS = {
    "task": "the child task's name",
    "bind": "values for the child's parameters: {param: expression or {domain, params}}",
    "abstraction": "abstraction of this child's completion values in the parent (overrides the task's)",
}

#: What an expression reading a state variable of each kind gives.
_KIND_OF_VARIABLE = {"bool": "bool", "int": "num", "float": "num"}

#: The deepest chain of tasks a hierarchy may have (each level is a call frame of the executor).
MAX_TASK_DEPTH = 100

DEFAULT_PRIMITIVE_LEARNER = "primitive_value"
DEFAULT_BEHAVIOUR_LEARNER = "return_value"


def load_hierarchy(path: str | Path, overrides: list[str] | None = None, registry: Registry | None = None) -> Hierarchy:
    """Load, check and build a hierarchy file. Raises ConfigError listing every problem."""
    path = find_hierarchy(path)
    return build_hierarchy(read_hierarchy_file(path, overrides), path, registry or get_registry())


def check_hierarchy(
    path: str | Path, overrides: list[str] | None = None, registry: Registry | None = None
) -> Hierarchy:
    """Check a hierarchy file without constructing its learners (``hrlkit validate``).

    Raises ConfigError listing every problem; the returned hierarchy has no
    learners and cannot be trained.
    """
    path = find_hierarchy(path)
    return build_hierarchy(read_hierarchy_file(path, overrides), path, registry or get_registry(), learners=False)


def _bare_name(value: str) -> bool:
    """A name such as ``race``, not a path: no folder and no suffix."""
    return "/" not in value and os.sep not in value and not Path(value).suffix


def find_hierarchy(path: str | Path) -> Path:
    """The file ``path`` names; a bare name that is no file (``vancouver``) is a shipped hierarchy."""
    path = Path(path)
    text = str(path)
    if path.exists() or "/" in text or os.sep in text or path.suffix:
        return path
    from . import SHIPPED

    shipped = sorted(p.stem for p in SHIPPED.glob("*.yaml"))
    if text in shipped:
        return SHIPPED / f"{text}.yaml"
    raise ConfigError(
        Diagnostic(
            Location(text),
            f"no such file, and no shipped hierarchy of that name{did_you_mean(text, shipped)}; "
            f"shipped: {', '.join(shipped)}",
        )
    )


def read_hierarchy_file(path: Path, overrides: list[str] | None = None) -> Any:
    """The file's YAML data (positions kept for messages) with the ``--set`` overrides applied."""
    path = find_hierarchy(path)
    data = load_marked(path)
    if overrides:
        apply_overrides(data, overrides, str(path))
    return data


def parse_override(item: str) -> tuple[list[str], Any]:
    if "=" not in item:
        raise ConfigError(
            Diagnostic(Location(f"--set {item}"), "expected KEY=VALUE with a dotted KEY, e.g. training.steps=5000")
        )
    key, raw = item.split("=", 1)
    parts = [k for k in key.strip().split(".")]
    if not key.strip() or any(not k for k in parts):
        raise ConfigError(Diagnostic(Location(f"--set {item}"), "the key must be dotted names, e.g. training.seed"))
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return parts, value


def apply_overrides(data: Any, overrides: list[str], file: str) -> None:
    """Apply dotted ``KEY=VALUE`` overrides to loaded YAML data in place."""
    if not isinstance(data, dict):
        return
    for item in overrides:
        parts, value = parse_override(item)
        label = f"--set {item}"
        node = data
        for depth, key in enumerate(parts[:-1]):
            child = node.get(key) if isinstance(node, dict) else None
            if child is None:
                if not isinstance(node, dict):
                    raise ConfigError(Diagnostic(Location(label), f"'{'.'.join(parts[: depth + 1])}' is not a mapping"))
                if depth == 1 and parts[0] == "tasks" and node:  # a new task from --set is a misspelt one
                    raise ConfigError(
                        Diagnostic(
                            Location(label),
                            f"no task '{key}'{did_you_mean(key, list(node))}; tasks: {', '.join(node)}",
                        )
                    )
                child = MarkedDict()
                child.file = file
                node[key] = child
                _label(node, key, label)
            elif not isinstance(child, dict):
                raise ConfigError(
                    Diagnostic(
                        Location(label), f"'{'.'.join(parts[: depth + 1])}' is not a mapping, so it has no sub-keys"
                    )
                )
            node = child
        node[parts[-1]] = _marked(value, label)
        _label(node, parts[-1], label)


def _label(node: dict, key: str, label: str) -> None:
    if isinstance(node, MarkedDict):
        node.override_labels[key] = label


def _marked(value: Any, label: str) -> Any:
    """A --set value with every mapping and list inside it placed at the option (for messages)."""
    if isinstance(value, dict):
        out = MarkedDict({k: _marked(v, label) for k, v in value.items()})
        out.label = label
        return out
    if isinstance(value, list):
        items = MarkedList(_marked(v, label) for v in value)
        items.label = label
        return items
    return value


class _Builder:
    """Builds a Hierarchy, collecting every problem on the way."""

    def __init__(self, data: Any, path: Path, registry: Registry, learners: bool = True):
        self.learners = learners  # False: check the learners' settings, construct none
        self.data = data
        self.path = path
        self.file = str(path)
        self.registry = registry
        self.diags: list[Diagnostic] = []
        self.functions: dict = {}
        # The resolved configuration: where in the document each component was named (by the identity of
        # the params mapping handed to resolve), and what replaces it there once resolved.
        self._sites: dict[int, tuple[Any, Any, str, Any]] = {}
        self._patches: dict[int, dict] = {}
        self._keep: list = []  # keeps patched containers alive, so that their ids stay theirs
        self._path_params: dict[int, list[str]] = {}  # resolved params mapping -> its path parameters

    def error(self, location: Location | None, message: str) -> None:
        self.diags.append(Diagnostic(location or Location(self.file), message))

    # -- small checks -------------------------------------------------------------
    def check_keys(self, mapping: dict, allowed_keys: dict, what: str) -> None:
        for key in mapping:
            if key not in allowed_keys:
                self.error(
                    where(mapping, key),
                    f"unknown key '{key}' in {what}{did_you_mean(key, allowed_keys)}; {allowed(allowed_keys)}",
                )

    def expect(self, container: Any, key: Any, types: tuple, what: str) -> bool:
        value = container[key]
        if isinstance(value, bool) and bool not in types:
            ok = False
        else:
            ok = isinstance(value, types)
        if not ok:
            names = " or ".join(_TYPE_NAMES.get(t, t.__name__) for t in types)
            self.error(where(container, key, value=True), f"{what} must be {names}, got {_kind(value)}")
        return ok

    def component_spec(
        self, container: Any, key: Any, kind: str, what: str
    ) -> tuple[Component | None, dict, Location | None]:
        """Parse `name` or `{name, params}` naming a registered component."""
        value = container[key]
        loc = where(container, key, value=True)
        name: Any
        params: Any
        if isinstance(value, str):
            name, params = value, {}
        elif isinstance(value, dict):
            self.check_keys(value, {"name": "", "params": ""}, what)
            name = value.get("name")
            params = value.get("params", {})
            if name is None:
                self.error(loc, f"{what} needs a 'name' ({allowed(self.registry.names(kind))})")
                return None, {}, loc
            if not isinstance(name, str):
                self.error(where(value, "name", value=True), f"{what} name must be text, got {_kind(name)}")
                return None, {}, loc
            if params is None:
                params = {}
            if not isinstance(params, dict):
                self.error(where(value, "params", value=True), f"{what} params must be a mapping, got {_kind(params)}")
                params = {}
            loc = where(value, "name", value=True)
        else:
            self.error(loc, f"{what} must be a name or {{name, params}}, got {_kind(value)}")
            return None, {}, loc
        comp = self.registry.find(kind, name)
        if comp is None:
            self.error(
                loc,
                f"unknown {kind} '{name}'{did_you_mean(name, self.registry.names(kind))}; "
                f"{allowed(self.registry.names(kind))}",
            )
            return None, {}, loc
        self.site(params, container, key)
        return comp, params, loc

    def site(self, params: Any, container: Any, key: Any, name_key: str = "name") -> None:
        """Note that the component whose ``params`` these are is named at ``container[key]``."""
        self._sites[id(params)] = (container, key, name_key, params)

    def patch(self, container: Any, key: Any, value: Any) -> None:
        """In the resolved configuration, ``container[key]`` is ``value``."""
        self._patches.setdefault(id(container), {})[key] = value
        self._keep.append(container)

    def resolved_document(self) -> tuple[dict, list[tuple]]:
        """The file as built: every component written as {name, params} with every parameter resolved.

        Returns the document (plain data) and the key paths of its path-typed parameters.
        """
        paths: list[tuple] = []

        def plain(obj: Any, at: tuple) -> Any:
            if not isinstance(obj, (dict, list)):
                return obj
            patches = self._patches.get(id(obj), {})
            paths.extend(at + (k,) for k in self._path_params.get(id(obj), ()))
            items = obj.items() if isinstance(obj, dict) else enumerate(obj)
            got = {k: plain(patches[k] if k in patches else v, at + (k,)) for k, v in items}
            if isinstance(obj, list):
                return list(got.values())
            got.update({k: plain(v, at + (k,)) for k, v in patches.items() if k not in got})
            return got

        return plain(self.data, ()), paths

    def resolve(self, comp: Component, params: dict, context: str, at: Location | None = None) -> dict:
        n_before = len(self.diags)
        out = resolve_params(comp, params, self.diags, context)
        for i in range(n_before, len(self.diags)):
            if self.diags[i].location is None:
                # An unwritten params mapping has no position: point at the component's name.
                self.diags[i] = Diagnostic(at or Location(self.file), self.diags[i].message)
        from_command_line = getattr(params, "override_labels", {})
        file_names = []
        for p in comp.params:
            if p.type in ("path", "output") and isinstance(out.get(p.name), str) and len(self.diags) == n_before:
                if p.type == "path":
                    file_names.append(p.name)
                value = out[p.name]
                if p.search is not None and _bare_name(value):
                    found = sorted(Path(p.search).glob(f"{value}.*"))
                    if not found:
                        names = sorted({f.stem for f in Path(p.search).glob("*.*")})
                        self.error(
                            where(params, p.name, value=True) if p.name in params else at,
                            f"{context}{comp.kind} '{comp.name}' parameter '{p.name}': no file named '{value}' in "
                            f"{p.search}{did_you_mean(value, names)}; {allowed(names)}, or a path",
                        )
                        continue
                    out[p.name] = str(found[0].resolve())
                elif not Path(value).is_absolute():
                    # Relative to the hierarchy's folder, whether written in the file or given with --set:
                    # a line copied from the file to --set means the same.
                    got = (self.path.parent / value).resolve()
                    here = (Path.cwd() / value).resolve()
                    if p.type == "path" and p.name in from_command_line and not got.exists() and here.exists():
                        self.error(
                            where(params, p.name, value=True),
                            f"{context}{comp.kind} '{comp.name}' parameter '{p.name}': no file {got} (a relative "
                            f"path given with --set is read from the hierarchy's folder, as in the file); "
                            f"for the file here, give {here}",
                        )
                        continue
                    out[p.name] = str(got)
        site = self._sites.get(id(params))
        if site is not None and len(self.diags) == n_before:
            container, key, name_key, _ = site
            resolved = {p.name: out[p.name] for p in comp.params}
            if file_names:
                self._path_params[id(resolved)] = file_names
            self.patch(container, key, {name_key: comp.name, "params": resolved})
            self._keep.append(resolved)
        return out

    def condition(self, container: Any, key: Any, names: dict[str, Slot], what: str) -> Compiled | None:
        """An expression that must be true or false (a termination, a reward's `when`), compiled."""
        fn = self.compile(container, key, names, what)
        if fn is not None and kind_of(fn) == "num":
            self.error(
                where(container, key, value=True),
                f"{what} must be true or false (a comparison, and/or/not, or a true/false variable); "
                f"{_kind(container[key])} is a number",
            )
            return None
        return fn

    def compile(self, container: Any, key: Any, names: dict[str, Slot], what: str) -> Compiled | None:
        text = container[key]
        if not isinstance(text, (str, bool, int, float)):
            self.error(where(container, key, value=True), f"{what} must be an expression, got {_kind(text)}")
            return None
        try:
            fn, _ = compile_expr(text, names, self.functions)  # type: ignore[arg-type]  # a bare number or bool too
            return fn
        except ExprError as exc:
            loc = where(container, key, value=True)
            if loc is not None and loc.column is not None and isinstance(text, str):
                # Point at the offending character: in a scalar on one line, its column; in one written over
                # several lines, the line and column the character was written at.
                if one_line(container, key):
                    loc = Location(loc.file, loc.line, loc.column + exc.column)
                else:
                    at = position_in(container, key, exc.column)
                    if at is not None:
                        loc = Location(loc.file, at[0], at[1])
            self.error(loc, f"{what}: {exc}")
            return None

    # -- the whole file -----------------------------------------------------------
    def build(self) -> Hierarchy | None:
        data = self.data
        if not isinstance(data, dict):
            self.error(
                Location(self.file, 1, 1),
                f"a hierarchy file must be a mapping with keys {', '.join(TOP_KEYS)}; got {_kind(data)}",
            )
            return None
        self.check_keys(data, TOP_KEYS, "the hierarchy file")
        version = data.get("format_version")
        if version is None:
            self.error(where(data), f"missing 'format_version' (this hrlkit reads format_version: {FORMAT_VERSION})")
        elif isinstance(version, bool) or version != FORMAT_VERSION:  # true == 1 in Python, not here
            self.error(
                where(data, "format_version", True),
                f"format_version {version!r} is not supported; this hrlkit reads format_version: {FORMAT_VERSION}",
            )
        for key in ("name", "description", "root"):
            if key in data:
                self.expect(data, key, (str,), f"'{key}'")

        simulator, sim_name, sim_params = self.build_simulator()
        tasks = data.get("tasks")
        if tasks is None:
            self.error(where(data), "missing 'tasks': a hierarchy needs at least one task")
            return None
        if not isinstance(tasks, dict) or not tasks:
            got = "an empty mapping" if isinstance(tasks, dict) else _kind(tasks)
            self.error(where(data, "tasks", True), f"'tasks' must be a non-empty mapping of task names, got {got}")
            return None
        if simulator is None:
            return None

        names = {
            v.name: Slot("state", i, _KIND_OF_VARIABLE.get(v.kind, "any")) for i, v in enumerate(simulator.variables)
        }
        self.functions = simulator.functions()
        derived = self.build_derived(names)
        variable_names = list(names)
        training = self.build_training()
        nodes = self.build_nodes(tasks, simulator, names)
        root_name = data.get("root", next(iter(tasks)))
        root = nodes.get(root_name) if isinstance(root_name, str) else None
        if isinstance(root_name, str) and root is None and root_name in tasks:
            return None  # the root task had errors of its own
        if root is None and isinstance(root_name, str):
            self.error(
                where(data, "root", True),
                f"root task '{root_name}' is not defined{did_you_mean(root_name, tasks)}; {allowed(tasks)}",
            )
        elif root is not None and root.params:
            self.error(
                where(data, "root", True) if "root" in data else root.location,
                f"the root task '{root.name}' cannot take parameters ({', '.join(root.params)})",
            )
        if self.diags:
            return None
        self.check_cycles(tasks, root_name)
        if self.diags or root is None:
            return None
        hierarchy = Hierarchy(
            name=data.get("name", self.path.stem),
            path=self.path,
            nodes=nodes,
            root=root,
            simulator=simulator,
            simulator_name=sim_name,
            simulator_params=sim_params,
            derived=derived,
            variable_names=variable_names,
            training=training,
            raw=data,
        )
        self.build_behaviours(hierarchy)
        self.build_learners(hierarchy, tasks)
        if self.diags:
            return None
        hierarchy.resolved, hierarchy.file_params = self.resolved_document()
        return hierarchy

    def _learner_params(self, node: Node) -> list:
        comp = self.registry.find("learner", node.learner_name) if node.learner_name else None
        return list(comp.params) if comp is not None else []

    def build_simulator(self) -> tuple[Simulator | None, str, dict]:
        data = self.data
        if "simulator" not in data:
            self.error(where(data), f"missing 'simulator' ({allowed(self.registry.names('simulator'))})")
            return None, "", {}
        comp, params, loc = self.component_spec(data, "simulator", "simulator", "'simulator'")
        if comp is None:
            return None, "", {}
        n_before = len(self.diags)
        resolved = self.resolve(comp, params, "", loc)
        if len(self.diags) > n_before:
            return None, comp.name, resolved
        try:
            sim = comp.factory(**resolved)
        except HrlkitError as exc:
            for line in str(exc).splitlines():
                self.error(loc, f"simulator '{comp.name}': {line}")
            return None, comp.name, resolved
        except (ValueError, TypeError, OSError) as exc:
            self.error(loc, f"simulator '{comp.name}' could not start: {exc}")
            return None, comp.name, resolved
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # plugin code is untrusted: name it, never a traceback
            self.error(loc, f"simulator '{comp.name}' could not start: {_crash(comp, exc)}")
            return None, comp.name, resolved
        return sim, comp.name, resolved

    def build_derived(self, names: dict[str, Slot]) -> list:
        derived = self.data.get("derived")
        if derived is None:
            return []
        if not isinstance(derived, dict):
            self.error(
                where(self.data, "derived", True),
                f"'derived' must be a mapping of name: expression, got {_kind(derived)}",
            )
            return []
        out = []
        for name in derived:
            if not isinstance(name, str) or not name.isidentifier():
                self.error(where(derived, name), f"derived feature name '{name}' must be an identifier")
                continue
            if name in names:
                self.error(where(derived, name), f"derived feature '{name}' clashes with a simulator variable")
                continue
            # A feature may use the variables and the features defined above it.
            fn = self.compile(derived, name, names, f"derived feature '{name}'")
            if fn is not None:
                names[name] = Slot("state", len(names), kind_of(fn))
                out.append((name, fn))
        return out

    def build_training(self) -> dict:
        training = self.data.get("training", {})
        if training is None:
            training = {}
        if not isinstance(training, dict):
            self.error(where(self.data, "training", True), f"'training' must be a mapping, got {_kind(training)}")
            training = {}
        comp = Component("settings", "training", dict, TRAINING_PARAMS)
        self.check_keys(training, {p.name: p.doc for p in TRAINING_PARAMS}, "'training'")
        known = {k: v for k, v in training.items() if comp.param(k) is not None}
        if isinstance(training, MarkedDict):
            marked = MarkedDict(known)
            marked.file, marked.mark = training.file, training.mark
            marked.key_marks, marked.value_marks = training.key_marks, training.value_marks
            marked.override_labels = getattr(training, "override_labels", {})
            known = marked
        resolved = resolve_params(comp, known, self.diags, "")
        self.patch(self.data, "training", resolved)
        return resolved

    def build_nodes(self, tasks: dict, simulator: Simulator, names: dict[str, Slot]) -> dict[str, Node]:
        nodes: dict[str, Node] = {}
        specs: dict[str, dict] = {}
        # First pass: every task exists with its params and kind, so children can refer to any of them.
        for name, spec in tasks.items():
            loc = where(tasks, name)
            if not isinstance(name, str) or not name.isidentifier():
                self.error(loc, f"task name '{name}' must be an identifier (letters, digits, _)")
                continue
            if spec is None:
                spec = MarkedDict()
            if not isinstance(spec, dict):
                self.error(
                    where(tasks, name, True),
                    f"task '{name}' must be a mapping of {', '.join(TASK_KEYS)}; got {_kind(spec)}",
                )
                continue
            self.check_keys(spec, TASK_KEYS, f"task '{name}'")
            params: tuple[str, ...] = ()
            if "params" in spec and self.expect(spec, "params", (list,), f"task '{name}' params"):
                good = []
                for i, p in enumerate(spec["params"]):
                    if not isinstance(p, str) or not p.isidentifier():
                        self.error(where(spec["params"], i), f"task '{name}' parameter '{p}' must be an identifier")
                    elif p in names:
                        self.error(
                            where(spec["params"], i),
                            f"task '{name}' parameter '{p}' has the name of a state variable; choose another name",
                        )
                    else:
                        good.append(p)
                params = tuple(good)
            if "action" in spec:
                kind = "primitive"
                for bad in ("children", "behaviour"):
                    if bad in spec:
                        self.error(where(spec, bad), f"primitive task '{name}' (it has an action) cannot have '{bad}'")
            elif "behaviour" in spec:
                kind = "behaviour"
            elif "children" in spec:
                kind = "composite"
            else:
                self.error(
                    loc,
                    f"task '{name}' needs 'children' (a composite task), 'action' (a primitive) "
                    f"or 'behaviour' (a hard-coded task)",
                )
                continue
            nodes[name] = Node(name=name, kind=kind, params=params, location=loc, doc=str(spec.get("doc", "")))
            specs[name] = spec
        for name, node in nodes.items():
            spec = specs[name]
            task_names = dict(names)
            task_names.update({p: Slot("param", i) for i, p in enumerate(node.params)})
            ctx = BuildContext(simulator, task_names, name, self.path.parent, self.registry)
            self.build_task(node, spec, ctx, nodes, tasks, simulator)
        return nodes

    def build_task(
        self, node: Node, spec: dict, ctx: BuildContext, nodes: dict, tasks: dict, simulator: Simulator
    ) -> None:
        name = node.name
        if "termination" in spec:
            node.termination = self.predicate(spec, "termination", ctx, f"task '{name}' termination")
        elif node.kind != "primitive":
            self.error(
                node.location,
                f"task '{name}' needs a 'termination' predicate (e.g. \"false\" to run until the episode ends)",
            )
        if "abstraction" in spec:
            fn = self.abstraction(spec, "abstraction", ctx, f"task '{name}' abstraction")
            if fn is not None:
                node.abstraction = fn
        else:
            # Without an abstraction a task sees every variable and its own parameters.
            node.abstraction = identity_abstraction(len(ctx.names) - len(node.params), len(node.params))
        if "rewards" in spec:
            node.rewards = self.rewards(spec, ctx, name)
        if node.kind == "primitive":
            self.build_primitive(node, spec, ctx, simulator)
        else:
            if "children" not in spec:
                self.error(node.location, f"task '{name}' needs 'children': the primitives its behaviour drives")
            else:
                self.build_children(node, spec, ctx, nodes, tasks)
        if node.kind == "behaviour":
            comp, params, loc = self.component_spec(spec, "behaviour", "task", f"task '{name}' behaviour")
            if comp is not None:
                resolved = self.resolve(comp, params, f"task '{name}': ", loc)
                node.behaviour = (comp, resolved, loc, ctx)

    def build_primitive(self, node: Node, spec: dict, ctx: BuildContext, simulator: Simulator) -> None:
        if not self.expect(spec, "action", (str,), f"task '{node.name}' action"):
            return
        action = spec["action"]
        names = [a.name for a in simulator.actions]
        if action not in names:
            self.error(
                where(spec, "action", True),
                f"task '{node.name}': the simulator has no action '{action}'"
                f"{did_you_mean(action, names)}; {allowed(names)}",
            )
            return
        node.action = names.index(action)
        act = simulator.actions[node.action]
        if "args" in spec:
            if not self.expect(spec, "args", (list,), f"task '{node.name}' args"):
                return
            if len(spec["args"]) != len(act.args):
                self.error(
                    where(spec, "args", True),
                    f"task '{node.name}': action '{action}' takes "
                    f"{len(act.args)} argument(s) ({', '.join(act.args)}), "
                    f"got {len(spec['args'])}",
                )
                return
            fns = [
                self.compile(spec["args"], i, ctx.names, f"task '{node.name}' args[{i}]")
                for i in range(len(spec["args"]))
            ]
            if all(f is not None for f in fns):
                node.args = lambda s, p, fns=fns: tuple(f(s, p) for f in fns)

    def build_children(self, node: Node, spec: dict, ctx: BuildContext, nodes: dict, tasks: dict) -> None:
        children = spec["children"]
        if not isinstance(children, list) or not children:
            self.error(
                where(spec, "children", True),
                f"task '{node.name}' children must be a non-empty list, got {_kind(children)}",
            )
            return
        for slot, entry in enumerate(children):
            loc = where(children, slot)
            child_name: Any
            bind: Any
            if isinstance(entry, str):
                child_name, bind = entry, {}
                entry_map = None
            elif isinstance(entry, dict):
                self.check_keys(entry, CHILD_KEYS, f"a child of task '{node.name}'")
                child_name = entry.get("task")
                bind = entry.get("bind", {}) or {}
                entry_map = entry
                if child_name is None:
                    self.error(loc, f"a child of task '{node.name}' needs 'task': the child's name")
                    continue
                if not isinstance(bind, dict):
                    self.error(
                        where(entry, "bind", True),
                        f"'bind' must be a mapping of parameter: expression, got {_kind(bind)}",
                    )
                    continue
                loc = where(entry, "task", True)
            else:
                self.error(
                    loc, f"a child of task '{node.name}' must be a task name or {{task, bind}}, got {_kind(entry)}"
                )
                continue
            if not isinstance(child_name, str):
                self.error(loc, f"a child of task '{node.name}' must name a task, got {_kind(child_name)}")
                continue
            child = nodes.get(child_name)
            if child is None:
                if child_name not in tasks:
                    self.error(
                        loc, f"task '{node.name}' lists unknown child '{child_name}'{did_you_mean(child_name, tasks)}"
                    )
                continue
            if node.kind == "behaviour" and child.kind != "primitive":
                self.error(
                    loc,
                    f"hard-coded task '{node.name}' can only drive primitive children; '{child_name}' is {child.kind}",
                )
                continue
            spec_obj = ChildSpec(node=child, slot=slot, bindings=[None] * len(child.params), location=loc)
            for key in bind:
                if key not in child.params:
                    self.error(
                        where(bind, key),
                        f"task '{child_name}' has no parameter '{key}'"
                        f"{did_you_mean(key, child.params)}; "
                        f"{allowed(child.params) if child.params else 'it takes none'}",
                    )
            for i, pname in enumerate(child.params):
                if pname not in bind:
                    if node.kind == "behaviour":
                        continue  # a behaviour supplies its children's arguments itself
                    self.error(
                        loc,
                        f"task '{node.name}' calls '{child_name}' without binding its parameter "
                        f"'{pname}' (add bind: {{{pname}: ...}})",
                    )
                    continue
                value = bind[pname]
                if isinstance(value, dict):
                    if spec_obj.domain is not None:
                        self.error(where(bind, pname, True), "only one parameter of a child can range over a domain")
                        continue
                    domain = self.domain(bind, pname, ctx, f"parameter '{pname}' of child '{child_name}'")
                    if domain is not None:
                        spec_obj.domain_param, spec_obj.domain = i, domain
                else:
                    spec_obj.bindings[i] = self.compile(bind, pname, ctx.names, f"binding {child_name}({pname})")
            if entry_map is not None and "abstraction" in entry_map:
                spec_obj.abstraction = self.abstraction(
                    entry_map, "abstraction", ctx, f"abstraction of child '{child_name}'"
                )
            node.children.append(spec_obj)

    # -- component-backed pieces ------------------------------------------------------
    def predicate(self, spec: dict, key: str, ctx: BuildContext, what: str) -> Compiled | None:
        value = spec[key]
        if isinstance(value, (str, bool, int)) and not isinstance(value, dict):
            return self.condition(spec, key, ctx.names, what)
        comp, params, loc = self.component_spec(spec, key, "termination", what)
        return self.instantiate(comp, params, loc, ctx, what)

    def abstraction(self, spec: dict, key: str, ctx: BuildContext, what: str) -> Compiled | None:
        value = spec[key]
        if isinstance(value, list):
            for i, name in enumerate(value):
                if not isinstance(name, str) or name not in ctx.names:
                    self.error(
                        where(value, i),
                        f"{what} names unknown variable '{name}'{did_you_mean(name, ctx.names)}; {allowed(ctx.names)}",
                    )
            if any(not isinstance(n, str) or n not in ctx.names for n in value):
                return None
            return variables_abstraction([ctx.names[n] for n in value])
        comp, params, loc = self.component_spec(spec, key, "abstraction", what)
        return self.instantiate(comp, params, loc, ctx, what)

    def rewards(self, spec: dict, ctx: BuildContext, task: str) -> list:
        value = spec["rewards"]
        if not isinstance(value, list):
            self.error(where(spec, "rewards", True), f"task '{task}' rewards must be a list, got {_kind(value)}")
            return []
        out = []
        for i, item in enumerate(value):
            what = f"task '{task}' rewards[{i}]"
            if isinstance(item, dict) and "name" not in item:
                self.check_keys(item, {"when": "", "value": ""}, what)
                if "value" not in item:
                    self.error(where(value, i), f"{what} needs 'value' (and optionally 'when')")
                    continue
                if not isinstance(item["value"], (int, float)) or isinstance(item["value"], bool):
                    self.error(where(item, "value", True), f"{what} value must be a number, got {_kind(item['value'])}")
                    continue
                if not math.isfinite(item["value"]):
                    self.error(where(item, "value", True), f"{what} value must be a finite number, got {item['value']}")
                    continue
                cond = (
                    self.condition(item, "when", ctx.names, f"{what} when")
                    if "when" in item
                    else set_reads(lambda s, p: True, ())
                )
                if cond is not None:
                    amount = float(item["value"])
                    out.append(carry_reads(lambda s, p, c=cond, v=amount: v if c(s, p) else 0.0, cond))
                continue
            comp, params, loc = self.component_spec(value, i, "reward", what)
            fn = self.instantiate(comp, params, loc, ctx, what)
            if fn is not None:
                out.append(fn)
        return out

    def domain(self, bind: dict, key: str, ctx: BuildContext, what: str) -> Compiled | None:
        spec = bind[key]
        if "domain" not in spec:
            self.error(where(bind, key, True), f"{what} must be an expression or {{domain: NAME, params: ...}}")
            return None
        self.check_keys(spec, {"domain": "", "params": ""}, what)
        shim = MarkedDict({"name": spec["domain"], "params": spec.get("params", {})})
        if isinstance(spec, MarkedDict):
            shim.file, shim.mark = spec.file, spec.mark
            shim.key_marks = {"name": spec.key_marks.get("domain"), "params": spec.key_marks.get("params")}
            shim.value_marks = {"name": spec.value_marks.get("domain"), "params": spec.value_marks.get("params")}
            shim.label = spec.label
        holder = MarkedDict({"d": shim})
        holder.file, holder.label = shim.file, shim.label
        holder.value_marks = {"d": shim.mark}
        comp, params, loc = self.component_spec(holder, "d", "domain", what)
        self.site(params, bind, key, "domain")
        return self.instantiate(comp, params, loc, ctx, what)

    def instantiate(
        self, comp: Component | None, params: dict, loc: Location | None, ctx: BuildContext, what: str
    ) -> Any:
        if comp is None:
            return None
        n_before = len(self.diags)
        resolved = self.resolve(comp, params, f"{what}: ", loc)
        if len(self.diags) > n_before:
            return None
        try:
            return comp.factory(ctx, **resolved)
        except ExprError as exc:
            self.error(loc, f"{what}: {exc}")
        except ConfigError as exc:  # a factory's own complaint: its messages, at the component's place
            for d in exc.diagnostics:
                self.error(loc, f"{what}: {d.message}")
        except (HrlkitError, ValueError, TypeError, KeyError) as exc:
            self.error(loc, f"{what}: {exc}")
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # plugin code is untrusted: name it, never a traceback
            self.error(loc, f"{what}: {_crash(comp, exc)}")
        return None

    # -- structure ------------------------------------------------------------------
    def check_cycles(self, tasks: dict, root_name: str) -> None:
        state: dict[str, int] = {}

        def children_of(name: str) -> list[tuple[str, Location | None]]:
            spec = tasks.get(name)
            if not isinstance(spec, dict):
                return []
            out = []
            kids = spec.get("children") or []
            for i, entry in enumerate(kids if isinstance(kids, list) else []):
                child = entry if isinstance(entry, str) else entry.get("task") if isinstance(entry, dict) else None
                if isinstance(child, str) and child in tasks:
                    out.append((child, where(kids, i)))
            return out

        def visit(start: str, limit: int | None) -> None:
            """Depth-first, with an explicit stack: a chain of any length cannot exhaust Python's."""
            path = [start]
            todo = [iter(children_of(start))]
            state[start] = 1
            while todo:
                step = next(todo[-1], None)
                if step is None:
                    state[path.pop()] = 2
                    todo.pop()
                    continue
                child, loc = step
                if state.get(child) == 1:
                    cycle = path[path.index(child) :] + [child]
                    self.error(loc, f"cycle in the task graph: {' -> '.join(cycle)}")
                elif state.get(child) is None:
                    if limit is not None and len(path) >= limit:
                        limit = None  # one report for the whole chain
                        self.error(
                            loc,
                            f"the task graph is deeper than {MAX_TASK_DEPTH} levels at '{child}' "
                            f"({' -> '.join(path[:3])} -> ...): a hierarchy that deep cannot run",
                        )
                        continue
                    state[child] = 1
                    path.append(child)
                    todo.append(iter(children_of(child)))

        if isinstance(root_name, str) and root_name in tasks:
            visit(root_name, MAX_TASK_DEPTH)  # what an episode calls: no deeper than the executor can go
        for name in tasks:
            if isinstance(name, str) and state.get(name) is None:
                visit(name, None)

    def build_behaviours(self, hierarchy: Hierarchy) -> None:
        """Construct the hard-coded tasks' behaviours (a learner may train one, so they come first)."""
        for node in hierarchy.nodes.values():
            if node.behaviour is None:
                continue
            bcomp, bparams, bloc, ctx = node.behaviour
            try:
                node.behaviour = bcomp.factory(node, ctx, **bparams)
            except (HrlkitError, ValueError, TypeError, OSError, KeyError) as exc:
                self.error(bloc, f"task '{node.name}': behaviour '{bcomp.name}' could not start: {exc}")
                node.behaviour = None
            except KeyboardInterrupt:
                raise
            except BaseException as exc:  # plugin code is untrusted: name it, never a traceback
                self.error(bloc, f"task '{node.name}': behaviour '{bcomp.name}' could not start: {_crash(bcomp, exc)}")
                node.behaviour = None

    def build_learners(self, hierarchy: Hierarchy, tasks: dict) -> None:
        defaults = self.data.get("defaults", {}) or {}
        if not isinstance(defaults, dict):
            self.error(where(self.data, "defaults", True), f"'defaults' must be a mapping, got {_kind(defaults)}")
            return
        self.check_keys(defaults, {"learner": "", "params": ""}, "'defaults'")
        default_name = defaults.get("learner", "maxq_q")
        if not isinstance(default_name, str):
            self.error(
                where(defaults, "learner", True), f"defaults.learner must be a learner name, got {_kind(default_name)}"
            )
            return
        if self.registry.find("learner", default_name) is None:
            self.error(
                where(defaults, "learner", True) or where(self.data),
                f"unknown learner '{default_name}'{did_you_mean(default_name, self.registry.names('learner'))}; "
                f"{allowed(self.registry.names('learner'))}",
            )
            return
        common = defaults.get("params", {}) or {}
        if not isinstance(common, dict):
            self.error(where(defaults, "params", True), f"defaults.params must be a mapping, got {_kind(common)}")
            common = {}
        used_common: set[str] = set()
        for node in hierarchy.nodes.values():
            node.hierarchy = hierarchy
            spec = tasks[node.name]
            fallback = {
                "primitive": DEFAULT_PRIMITIVE_LEARNER,
                "behaviour": DEFAULT_BEHAVIOUR_LEARNER,
                "composite": default_name,
            }[node.kind]
            comp: Component | None = None
            params: Any = {}
            loc = node.location
            if "learner" in spec:
                value = spec["learner"]
                if isinstance(value, dict) and "name" not in value:
                    self.check_keys(value, {"params": ""}, f"task '{node.name}' learner")
                    comp = self.registry.find("learner", fallback)
                    params = value.get("params", {}) or {}
                    if not isinstance(params, dict):
                        self.error(where(value, "params", True), "learner params must be a mapping")
                        params = {}
                    loc = where(spec, "learner", True)
                else:
                    comp, params, loc = self.component_spec(spec, "learner", "learner", f"task '{node.name}' learner")
                    if comp is None:
                        continue
            else:
                comp = self.registry.find("learner", fallback)
            if comp is None:
                self.error(loc, f"learner '{fallback}' is not registered (blocked?)")
                continue
            merged = MarkedDict()
            for key, val in common.items():
                if comp.param(key) is not None:
                    merged[key] = val
                    used_common.add(key)
            for key, val in params.items():
                merged[key] = val
            if isinstance(params, MarkedDict):
                merged.file, merged.mark = params.file, params.mark
                merged.key_marks.update(params.key_marks)
                merged.value_marks.update(params.value_marks)
                merged.override_labels.update(params.override_labels)
            if isinstance(common, MarkedDict):
                for key in common:
                    if key not in params and key in merged:
                        merged.key_marks[key] = common.key_marks.get(key)
                        merged.value_marks[key] = common.value_marks.get(key)
                        merged.file = common.file
                        if key in common.override_labels:
                            merged.override_labels[key] = common.override_labels[key]
            n_before = len(self.diags)
            self.site(merged, spec, "learner")
            resolved = self.resolve(comp, merged, f"task '{node.name}': ", loc)
            if len(self.diags) > n_before:
                continue
            node.learner_name, node.learner_params, node.learner_factory = comp.name, resolved, comp.factory
            if node.kind == "behaviour" and node.behaviour is None:
                continue  # its behaviour could not start (reported): nothing for a learner to check
            try:
                if comp.check is not None:
                    comp.check(node, **resolved)
                if self.learners:
                    node.learner = comp.factory(node, **resolved)
            except (HrlkitError, ValueError, TypeError) as exc:
                self.error(loc, f"task '{node.name}': learner '{comp.name}' could not start: {exc}")
                continue
            except KeyboardInterrupt:
                raise
            except BaseException as exc:  # plugin code is untrusted: name it, never a traceback
                self.error(loc, f"task '{node.name}': learner '{comp.name}' could not start: {_crash(comp, exc)}")
                continue
            if node.kind == "composite" and node.learner is not None and not node.learner.chooses:
                self.error(loc, f"task '{node.name}' is composite but learner '{comp.name}' cannot choose children")
        taken = sorted(
            {p.name for node in hierarchy.nodes.values() if node.learner_factory for p in self._learner_params(node)}
        )
        for key in common:
            if key not in used_common:
                self.error(
                    where(common, key),
                    f"defaults.params: no learner of this hierarchy takes '{key}'{did_you_mean(str(key), taken)}; "
                    f"{allowed(taken)}",
                )


def build_hierarchy(data: Any, path: Path, registry: Registry, learners: bool = True) -> Hierarchy:
    """Check loaded YAML data and build the hierarchy (without learners when ``learners`` is False)."""
    builder = _Builder(data, path, registry, learners)
    hierarchy = builder.build()
    if builder.diags:
        raise ConfigError(_sorted(builder.diags))
    assert hierarchy is not None
    return hierarchy


def _crash(comp: Component, exc: BaseException) -> str:
    """An exception a plugin did not mean to raise, named with the plugin that raised it."""
    origin = f"plugin '{comp.plugin}' ({comp.distribution})" if comp.plugin else "its plugin"
    if os.environ.get("HRLKIT_TRACEBACK"):
        traceback.print_exception(exc)
    return f"{type(exc).__name__}: {exc} (raised by {origin}; HRLKIT_TRACEBACK=1 shows where)"


def _sorted(diags: list[Diagnostic]) -> list[Diagnostic]:
    def key(d: Diagnostic) -> tuple[str, int, int]:
        loc = d.location
        return (loc.file if loc else "", (loc.line or 0) if loc else 0, (loc.column or 0) if loc else 0)

    seen, out = set(), []
    for d in sorted(diags, key=key):
        if str(d) not in seen:
            seen.add(str(d))
            out.append(d)
    return out


_TYPE_NAMES = {str: "text", int: "an integer", float: "a number", bool: "true/false", list: "a list", dict: "a mapping"}


def _kind(value: Any) -> str:
    """type_name, quoting short text and numbers so the user sees what was written."""
    if isinstance(value, str) and len(value) < 40:
        return f"text '{value}'"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"the number {value}"
    return type_name(value)
