"""The reference runtime of an exported policy: what a game loads, with nothing but Python's standard library.

``hrlkit export RUN_DIR`` writes one JSON file (its format: ``docs/export.md``);
this module reads it and acts greedily, exactly as the training-time greedy
policy does (``tests/test_export.py`` checks every state of the 5x5 taxi).
It imports nothing from hrlkit, numpy or any other package, so a game may copy
this one file::

    from hrlkit.runtime import ExportedPolicy       # or: from runtime import ExportedPolicy (a copy)
    policy = ExportedPolicy.load("taxi.policy.json")
    policy.reset()                                  # a new episode
    while True:
        levels = policy.act(state)                  # [(task, params, action, args)], root first
        if not levels:                              # the root task is over
            break
        task, params, action, args = levels[-1]     # the primitive: the game's action index and its arguments
        state = game.step(action, args)

Expressions (terminations, bindings, derived features, primitive arguments)
are hrlkit's expression language, parsed here by a small evaluator of the same
grammar and meaning.
"""

from __future__ import annotations

import json
import math
import operator
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

FORMAT = "hrlkit-exported-policy"
VERSION = 1

Fn = Callable[[tuple, tuple], Any]


class RuntimeError_(Exception):
    """The exported file cannot be read, or an expression fails in a state (division by zero)."""


# -- expressions ------------------------------------------------------------------------------------------------------

_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
    r"|(?P<op>==|!=|<=|>=|[<>()+\-*/%,]))"
)
_CMP = {"==": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


def _round(x: float) -> int:
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


_FUNCS: dict[str, tuple[int, Callable[..., Any]]] = {
    "abs": (1, abs),
    "floor": (1, math.floor),
    "round": (1, _round),
    "min": (2, min),
    "max": (2, max),
    "clip": (3, lambda x, lo, hi: min(max(x, lo), hi)),
}


def compile_expression(text: str, names: dict[str, tuple[str, int]]) -> Fn:
    """f(state, params) for an expression; ``names`` maps a name to ("state" | "param", index)."""
    tokens: list[tuple[str, str]] = []
    pos, text = 0, str(text)
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise RuntimeError_(f"'{text}': unexpected character {text[pos]!r}")
        pos = m.end()
        kind = m.lastgroup or ""
        tokens.append((kind, m.group(kind)))
    tokens.append(("end", ""))
    i = 0

    def peek() -> tuple[str, str]:
        return tokens[i]

    def take() -> tuple[str, str]:
        nonlocal i
        i += 1
        return tokens[i - 1]

    def expect(value: str) -> None:
        if take()[1] != value:
            raise RuntimeError_(f"'{text}': expected '{value}'")

    def chain(word: str, operand: Callable[[], Fn]) -> Fn:
        parts = [operand()]
        while peek() == ("name", word):
            take()
            parts.append(operand())
        if len(parts) == 1:
            return parts[0]
        if len(parts) == 2:  # as Python (and hrlkit) evaluate them: the deciding operand
            a, b = parts
            if word == "or":
                return lambda s, p: a(s, p) or b(s, p)
            return lambda s, p: a(s, p) and b(s, p)
        if word == "or":
            return lambda s, p: any(f(s, p) for f in parts)
        return lambda s, p: all(f(s, p) for f in parts)

    def or_() -> Fn:
        return chain("or", and_)

    def and_() -> Fn:
        return chain("and", not_)

    def not_() -> Fn:
        if peek() == ("name", "not"):
            take()
            inner = not_()
            return lambda s, p: not inner(s, p)
        return compare()

    def compare() -> Fn:
        left = sum_()
        kind, op = peek()
        if kind == "op" and op in _CMP:
            take()
            right, fn = sum_(), _CMP[op]
            return lambda s, p: fn(left(s, p), right(s, p))
        return left

    def sum_() -> Fn:
        left = product()
        while peek()[0] == "op" and peek()[1] in ("+", "-"):
            fn = operator.add if take()[1] == "+" else operator.sub
            left = _binary(fn, left, product())
        return left

    def product() -> Fn:
        left = unary()
        while peek()[0] == "op" and peek()[1] in ("*", "/", "%"):
            op = take()[1]
            right = unary()
            left = _binary(operator.mul, left, right) if op == "*" else _divide(op, left, right, text)
        return left

    def unary() -> Fn:
        if peek() == ("op", "-"):
            take()
            inner = unary()
            return lambda s, p: -inner(s, p)
        return atom()

    def atom() -> Fn:
        kind, val = take()
        if kind == "num":
            number = float(val) if any(c in val for c in ".eE") else int(val)
            return lambda s, p: number
        if kind == "op" and val == "(":
            inner = or_()
            expect(")")
            return inner
        if kind == "name":
            if val in ("true", "false"):
                flag = val == "true"
                return lambda s, p: flag
            if peek() == ("op", "("):
                return call(val)
            if val not in names:
                raise RuntimeError_(f"'{text}': unknown name '{val}'")
            where, index = names[val]
            if where == "state":
                return lambda s, p: s[index]
            return lambda s, p: p[index]
        raise RuntimeError_(f"'{text}': unexpected '{val}'")

    def call(name: str) -> Fn:
        expect("(")
        args = [or_()]
        while peek() == ("op", ","):
            take()
            args.append(or_())
        expect(")")
        if name == "if_else" and len(args) == 3:
            c, a, b = args
            return lambda s, p: a(s, p) if c(s, p) else b(s, p)
        if name not in _FUNCS or _FUNCS[name][0] != len(args):
            raise RuntimeError_(f"'{text}': {name}() with {len(args)} argument(s) is not a function of the format")
        fn = _FUNCS[name][1]
        return lambda s, p: fn(*(f(s, p) for f in args))

    if peek()[0] == "end":
        raise RuntimeError_("empty expression")
    out = or_()
    if peek()[0] != "end":
        raise RuntimeError_(f"'{text}': unexpected '{peek()[1]}'")
    return out


def _binary(fn: Callable[[Any, Any], Any], left: Fn, right: Fn) -> Fn:
    return lambda s, p: fn(left(s, p), right(s, p))


def _divide(op: str, left: Fn, right: Fn, text: str) -> Fn:
    fn = operator.truediv if op == "/" else operator.mod

    def divide(s: tuple, p: tuple) -> Any:
        a, b = left(s, p), right(s, p)
        if b == 0:
            raise RuntimeError_(f"'{text}' divides by zero ({a} {op} {b})")
        return fn(a, b)

    return divide


# -- the policy -------------------------------------------------------------------------------------------------------


def _tuple(value: Any) -> Any:
    """JSON lists back to the tuples the tables were keyed by."""
    return tuple(_tuple(v) for v in value) if isinstance(value, list) else value


def _table(entries: list) -> dict:
    return {(_tuple(z), _tuple(key)): value for z, key, value in entries}


class _Task:
    def __init__(self, name: str, spec: dict, variables: list[str]):
        self.name, self.kind = name, spec["kind"]
        self.params: list[str] = list(spec.get("params", []))
        names = {n: ("state", i) for i, n in enumerate(variables)}
        names.update({n: ("param", i) for i, n in enumerate(self.params)})
        self.names = names
        self.termination = compile_expression(spec["termination"], names) if "termination" in spec else None
        self.abstraction = self._abstraction(spec["abstraction"])
        self.state_part = self._state_part(spec["abstraction"])
        self.action = spec.get("action")
        self.args = [compile_expression(a, names) for a in spec["args"]] if spec.get("args") is not None else None
        self.children = spec.get("children", [])
        self.binds: list[list] = []  # per child: its bindings, compiled (ExportedPolicy fills them in)
        self.learner = spec.get("learner") or {}
        self.slot_abstractions = [
            self._abstraction(c["abstraction"]) if c.get("abstraction") is not None else None for c in self.children
        ]
        self.slot_state_parts = [
            self._state_part(c["abstraction"]) if c.get("abstraction") is not None else self.state_part
            for c in self.children
        ]
        learner = self.learner
        self.kind_of_values = learner.get("kind")
        self.initial = learner.get("initial", 0.0)
        self.tables = {key: _table(learner[key]) for key in ("Q", "Ct", "C", "V") if key in learner}
        self.tried = {_tuple(k) for k in learner["tried"]} if "tried" in learner else None
        self.tried_key = learner.get("tried_key")  # per child slot: "state" (shared across parameters) or "with_params"
        self.mean = learner.get("mean")

    def _state_part(self, spec: dict) -> Callable[[tuple], tuple]:
        state = [self.names[n][1] for n in spec["state"]]
        return lambda s: tuple(s[i] for i in state)

    def _abstraction(self, spec: dict) -> Callable[[tuple, tuple], tuple]:
        state = [self.names[n][1] for n in spec["state"]]
        params = [self.names[n][1] for n in spec["params"]]
        return lambda s, p: tuple(s[i] for i in state) + tuple(p[i] for i in params)

    def terminated(self, s: tuple, p: tuple) -> bool:
        return self.termination is not None and bool(self.termination(s, p))


class ExportedPolicy:
    """Greedy execution of an exported hierarchy, one primitive action per call of :meth:`act`."""

    def __init__(self, document: dict):
        if not isinstance(document, dict) or document.get("format") != FORMAT:
            raise RuntimeError_(f"not an exported hrlkit policy (format '{FORMAT}')")
        if document.get("version") != VERSION:
            raise RuntimeError_(f"exported policy version {document.get('version')}; this runtime reads {VERSION}")
        self.document = document
        self.variables: list[str] = list(document["variables"])
        self._derived = []
        names = {n: ("state", i) for i, n in enumerate(self.variables)}
        for d in document.get("derived", []):
            self._derived.append(compile_expression(d["expr"], names))
            names[d["name"]] = ("state", len(names))
        everything = self.variables + [d["name"] for d in document.get("derived", [])]
        self.tasks = {name: _Task(name, spec, everything) for name, spec in document["tasks"].items()}
        for task in self.tasks.values():  # each child's bindings, compiled in its parent's names
            task.binds = [
                [
                    None if b is None or isinstance(b, dict) else compile_expression(b, task.names)
                    for b in (child.get("bind_list") or [])
                ]
                for child in task.children
            ]
        self.root = self.tasks[document["root"]]
        self.stack: list[tuple[_Task, tuple]] = []

    @classmethod
    def load(cls, path: str | Path) -> ExportedPolicy:
        return cls(json.loads(Path(path).read_text(encoding="utf-8")))

    def reset(self) -> None:
        """Forget the call stack: the next :meth:`act` starts a new episode at the root."""
        self.stack = []

    # -- the state and the children ------------------------------------------------------------------------------
    def augment(self, state: tuple) -> tuple:
        for f in self._derived:
            state = state + (f(state, ()),)
        return state

    def _child_actions(self, task: _Task, s: tuple, p: tuple) -> list[tuple[_Task, tuple, tuple]]:
        """The executable children at s, as hrlkit offers them: (child, params, key), in the file's order."""
        out = []
        for slot, child in enumerate(task.children):
            node = self.tasks[child["task"]]
            binds = task.binds[slot]
            values = [None if b is None else b(s, p) for b in binds]
            domain = next((j for j, b in enumerate(child.get("bind_list") or []) if isinstance(b, dict)), None)
            options = [values] if domain is None else [values[:domain] + [v] + values[domain + 1 :]
                                                        for v in child["bind_list"][domain]["values"]]  # fmt: skip
            for vals in options:
                cp = tuple(vals)
                if node.kind != "primitive" and node.terminated(s, cp):
                    continue
                out.append((node, cp, (slot,) + cp))
        return out

    def _rebound(self, parent: _Task, s: tuple, pp: tuple, child: _Task, cp: tuple) -> bool:
        """The parent, called with pp, would no longer bind the child to cp (hrlkit's Node.rebound)."""
        slots = [i for i, c in enumerate(parent.children) if c["task"] == child.name]
        if not slots or child.kind == "primitive" or not child.params:
            return False
        if any(isinstance(b, dict) for i in slots for b in (parent.children[i].get("bind_list") or [])):
            return False  # a domain offers a choice, not a goal that can change
        return all(tuple(b(s, pp) for b in parent.binds[i]) != cp for i in slots)

    # -- values and choices --------------------------------------------------------------------------------------
    def value(self, task: _Task, s: tuple, p: tuple) -> float:
        kind = task.kind_of_values
        if task.kind == "primitive":
            v = task.tables["V"].get((task.abstraction(s, p), ()))
            if v is not None:
                return v
            return task.mean if task.mean is not None else task.initial
        if task.terminated(s, p):
            return 0.0
        actions = self._child_actions(task, s, p)
        if not actions:
            return 0.0
        if kind == "q":
            z = task.abstraction(s, p)
            return max(task.tables["Q"].get((z, key), task.initial) for _, _, key in actions)
        vs, keys, qs = self._q_tilde(task, s, p, actions)
        j = _argmax(qs)
        return vs[j] + task.tables["C"].get(keys[j], task.initial)

    def _q_tilde(self, task: _Task, s: tuple, p: tuple, actions: list) -> tuple[list, list, list]:
        z = task.abstraction(s, p)
        vs, keys = [], []
        for node, cp, key in actions:
            vs.append(self.value(node, s, cp))
            slot = task.slot_abstractions[key[0]]
            keys.append(((z if slot is None else slot(s, p)), key))
        return vs, keys, [v + task.tables["Ct"].get(k, task.initial) for v, k in zip(vs, keys)]

    def _choose(self, task: _Task, s: tuple, p: tuple) -> tuple[_Task, tuple]:
        actions = self._child_actions(task, s, p)
        if not actions:
            raise RuntimeError_(f"task '{task.name}' has no executable child in state {s}")
        if task.kind_of_values == "q":
            z = task.abstraction(s, p)
            qs = [task.tables["Q"].get((z, key), task.initial) for _, _, key in actions]
        else:
            vs, keys, qs = self._q_tilde(task, s, p, actions)
            if task.tried is not None:  # model-based MAXQ: an untried child only when no tried one is executable
                tried = []
                for (_, _, key), (z, _) in zip(actions, keys):
                    slot = key[0]
                    form = (task.tried_key or [])[slot] if task.tried_key else "with_params"
                    mz = task.slot_state_parts[slot](s) if form == "state" else (z, p)
                    tried.append((mz, key) in task.tried)
                if any(tried) and not all(tried):
                    qs = [q if t else -math.inf for q, t in zip(qs, tried)]
        node, cp, _ = actions[_argmax(qs) if len(qs) > 1 else 0]
        return node, cp

    # -- acting ----------------------------------------------------------------------------------------------------
    def act(self, state: tuple) -> list[tuple[str, tuple, int | None, Any]]:
        """(task, params, action, args) for every level, root first (empty once the root task is over)."""
        s = self.augment(tuple(state))
        if self.stack:
            self.stack.pop()  # the primitive of the last frame has run
            flags = [t.terminated(s, p) for t, p in self.stack]
            for level in range(1, len(flags)):
                if flags[level - 1]:
                    break
                child, cp = self.stack[level]
                if not flags[level] and cp:
                    parent, pp = self.stack[level - 1]
                    flags[level] = self._rebound(parent, s, pp, child, cp)
            if True in flags:
                del self.stack[flags.index(True) :]
        if not self.stack:
            if self.root.terminated(s, ()):
                return []
            self.stack.append((self.root, ()))
        while self.stack[-1][0].kind != "primitive":
            task, p = self.stack[-1]
            self.stack.append(self._choose(task, s, p))
        top, tp = self.stack[-1]
        args = [f(s, tp) for f in top.args] if top.args is not None else None
        return [(t.name, p, None, None) for t, p in self.stack[:-1]] + [(top.name, tp, top.action, args)]


def _argmax(values: list) -> int:
    """The first of the largest values (hrlkit's tie rule)."""
    best, best_i = -math.inf, 0
    for i, v in enumerate(values):
        if v > best:
            best, best_i = v, i
    return best_i
