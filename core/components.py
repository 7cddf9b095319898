"""Declarations of registered components and of their parameters.

A plugin registers a :class:`Component`: a kind (``simulator``, ``learner``,
...), a name that YAML files use, a factory, and the :class:`Param` list it
accepts. The validator, ``hrlkit plugins`` and the generated reference docs
all read these declarations, so they never disagree.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import types
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .errors import Diagnostic, allowed, did_you_mean
from .yamlio import where

#: The kinds of component a plugin can register, each with its hook.
KINDS = (
    "simulator",  # a world to act in
    "learner",  # trains one task node
    "task",  # a task type: hard-coded or policy-driven behaviour
    "abstraction",  # state abstraction Z_i
    "termination",  # termination predicate T_i
    "reward",  # pseudo-reward R~_i of a task
    "policy",  # a parameterised controller (e.g. the 15-weight Follow)
    "domain",  # a parameter domain: the values a child parameter takes
    "experiment",  # a named experiment for `hrlkit experiment`
)

#: The parameter types, and the Python types a YAML value of each may have.
TYPES: dict[str, tuple[type, ...]] = {
    "int": (int,),
    "float": (int, float),
    "bool": (bool,),
    "str": (str,),
    "list": (list,),
    "dict": (dict,),
    "path": (str,),  # a file read: relative paths are taken from the YAML file's folder; a run keeps a copy
    "output": (str,),  # a file written: a path like ``path``, but nothing to keep
    "any": (object,),
}


class _Required:
    """The default of a parameter that has none: the YAML must give it."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Param:
    """One parameter of a component: name, type, default and a one-line doc.

    ``type`` is one of int, float, bool, str, list, dict, any. A parameter
    without a default is required. ``choices`` restricts the value to a set;
    ``low``/``high`` bound a number (inclusive).
    """

    name: str
    type: str
    default: Any = REQUIRED
    doc: str = ""
    choices: Sequence[Any] | None = None
    low: float | None = None
    high: float | None = None
    #: A ``path`` parameter: the folder where a bare name (no folder, no suffix) is looked up as NAME.*
    search: str | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "type": self.type, "doc": self.doc}
        out["default"] = None if self.required else self.default
        out["required"] = self.required
        if self.choices is not None:
            out["choices"] = list(self.choices)
        if self.low is not None:
            out["low"] = self.low
        if self.high is not None:
            out["high"] = self.high
        return out


@dataclass
class Component:
    """A registered component: what YAML names, what builds it, what it takes."""

    kind: str
    name: str
    factory: Callable[..., Any]
    params: Sequence[Param] = ()
    doc: str = ""
    #: Filled by the registry: the plugin module and distribution it came from.
    plugin: str = ""
    distribution: str = ""
    extra: dict = field(default_factory=dict)
    #: A settings dataclass whose fields are the parameters (see :func:`setting`); then ``params`` is derived.
    settings: type | None = None
    #: Learners: ``check(node, **params)`` raises ValueError or ConfigError for a task it cannot train. The
    #: loader runs it, so ``hrlkit validate`` reports it without constructing the learner.
    check: Callable[..., None] | None = None

    def __post_init__(self) -> None:
        if self.settings is not None:
            if self.params:
                raise TypeError(f"{self.kind} '{self.name}' gives both settings and params; give one")
            self.params = params_of(self.settings)

    def param(self, name: str) -> Param | None:
        for p in self.params:
            if p.name == name:
                return p
        return None

    def describe(self) -> dict:
        return {
            "kind": self.kind,
            "name": self.name,
            "doc": self.doc,
            "plugin": self.plugin,
            "distribution": self.distribution,
            "params": [p.describe() for p in self.params],
        }


@dataclass
class Command:
    """A subcommand of the ``hrlkit`` command line, registered by a plugin (``register_commands``).

    ``arguments(parser)`` adds the command's arguments to its argparse parser;
    ``run(args)`` does the work and returns the exit status. Errors for the user
    are raised as :class:`~hrlkit.errors.HrlkitError` (one line each, exit 2).
    ``replay(run_dir, out, episode, fps)``, if given, draws a run folder the
    command wrote (:func:`hrlkit.job.open_command_folder`) for ``hrlkit replay``
    and returns what it drew: {"out", "frames", "line"} ("line": what the
    command line prints).
    """

    name: str
    help: str
    arguments: Callable[[Any], None]
    run: Callable[[Any], int]
    replay: Callable[[Any, Any, int, int], dict] | None = None
    #: Filled by the registry.
    plugin: str = ""
    distribution: str = ""

    def guarded(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``, plugin code: an HrlkitError or Ctrl-C goes on as it is; anything else it raises
        becomes one line naming ``what`` and the plugin (a PluginError), never a traceback."""
        from .errors import HrlkitError, PluginError

        try:
            return fn(*args)
        except (HrlkitError, KeyboardInterrupt):
            raise
        except BaseException as exc:  # plugin code is untrusted: name it, never a traceback
            raise PluginError(
                f"{what} of plugin '{self.plugin}' ({self.distribution}) failed: {type(exc).__name__}: {exc}"
            ) from None


def setting(
    default: Any = REQUIRED,
    doc: str = "",
    *,
    type: str | None = None,
    choices: Sequence[Any] | None = None,
    low: float | None = None,
    high: float | None = None,
    search: str | os.PathLike | None = None,
) -> Any:
    """One field of a component's settings dataclass: its default, its doc and its checks, in one place.

    ``type`` is needed only where the annotation does not say it (``path``, ``any``)::

        @dataclass(frozen=True)
        class TaxiSettings:
            rainy: bool = hrlkit.setting(False, "moves slip sideways with probability 0.2")
            max_steps: int = hrlkit.setting(200, "steps after which an episode is cut", low=1)

    ``Component(..., settings=TaxiSettings)`` then declares one :class:`Param` per field.

    A ``path`` is a file: relative to the hierarchy file's folder, whether written in the file or
    given with ``--set``; with ``search``, a bare name (``race``) is the file NAME.* in that folder. A run folder
    keeps a copy of every file its path parameters name.
    """
    meta = {
        "hrlkit": {
            "doc": doc,
            "type": type,
            "choices": choices,
            "low": low,
            "high": high,
            "search": None if search is None else str(search),
        }
    }
    if default is REQUIRED:
        return field(metadata=meta)
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


_ANNOTATION_TYPES = {int: "int", float: "float", bool: "bool", str: "str", list: "list", dict: "dict", tuple: "list"}


def _param_type(annotation: Any) -> str:
    """The Param type of a field annotation: ``float | None`` is float, ``list[str]`` is list."""
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        kinds = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _param_type(kinds[0]) if len(kinds) == 1 else "any"
    origin = typing.get_origin(annotation) or annotation
    return _ANNOTATION_TYPES.get(origin, "any")


def params_of(settings: type) -> tuple[Param, ...]:
    """The :class:`Param` declarations of a settings dataclass (fields made with :func:`setting`)."""
    if not dataclasses.is_dataclass(settings):
        raise TypeError(f"settings must be a dataclass, got {settings!r}")
    hints = typing.get_type_hints(settings)
    out = []
    for f in dataclasses.fields(settings):
        meta = f.metadata.get("hrlkit", {})
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = REQUIRED
        out.append(
            Param(
                f.name,
                meta.get("type") or _param_type(hints[f.name]),
                default,
                meta.get("doc", ""),
                choices=meta.get("choices"),
                low=meta.get("low"),
                high=meta.get("high"),
                search=meta.get("search"),
            )
        )
    return tuple(out)


def check_value(param: Param, value: Any) -> str | None:
    """Why ``value`` is not acceptable for ``param``, or None if it is."""
    allowed_types = TYPES.get(param.type, (object,))
    if param.type in ("int", "float") and isinstance(value, bool):
        return f"must be {param.type}, got bool"
    if param.type == "float" and value is not None and isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            return f"must be float, got '{value}'"
    if value is None and not param.required and param.default is None:
        return None
    if not isinstance(value, allowed_types):
        return f"must be {param.type}, got {type(value).__name__}"
    if param.choices is not None and value not in param.choices:
        hint = did_you_mean(str(value), [str(c) for c in param.choices])
        return f"must be one of {', '.join(map(str, param.choices))}, got '{value}'{hint}"
    if param.type in ("int", "float"):
        number = typing.cast(float, value)
        if param.type == "float" and not math.isfinite(number):
            return f"must be a finite number, got {value}"
        if param.low is not None and number < param.low:
            return f"must be >= {param.low}, got {value}"
        if param.high is not None and number > param.high:
            return f"must be <= {param.high}, got {value}"
    return None


def resolve_params(component: Component, given: dict | None, diagnostics: list[Diagnostic], context: str = "") -> dict:
    """Check ``given`` against the component's declared params; fill defaults.

    Problems are appended to ``diagnostics`` (with file positions when
    ``given`` was loaded by :mod:`hrlkit.yamlio`); the returned dict holds
    every declared parameter.
    """
    given = given if given is not None else {}
    label = f"{context}{component.kind} '{component.name}'" if component.kind != "settings" else f"'{component.name}'"
    out: dict[str, Any] = {}
    names = [p.name for p in component.params]
    for key in given:
        if key not in names:
            diagnostics.append(
                Diagnostic(
                    where(given, key), f"{label} has no parameter '{key}'{did_you_mean(key, names)}; {allowed(names)}"
                )
            )
    for p in component.params:
        if p.name in given:
            value = given[p.name]
            problem = check_value(p, value)
            if problem:
                diagnostics.append(
                    Diagnostic(where(given, p.name, value=True), f"{label} parameter '{p.name}' {problem}")
                )
            elif p.type == "float" and value is not None:
                value = float(value)
            out[p.name] = value
        elif p.required:
            diagnostics.append(Diagnostic(where(given), f"{label} needs parameter '{p.name}' ({p.doc})"))
        else:
            out[p.name] = p.default
    return out
