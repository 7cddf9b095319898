"""The hierarchy model: tasks (nodes), their children, and the built hierarchy.

A :class:`Hierarchy` is what :func:`hrlkit.loader.load_hierarchy` returns and
what the executor runs: a tree of :class:`Node` objects (primitive,
composite or hard-coded tasks) over one simulator. Plugins see it through
``node.hierarchy``: its ``name``, ``root``, ``simulator``, ``training``
settings, ``path`` (the file it came from), ``augment`` (derived features)
and ``shared``, a dictionary the learners of one hierarchy may use to share
what they learn (e.g. RAR's gain).
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import Location, SimulationError
from .expr import Slot, compile_expr, reads_of, set_reads
from .learner import ChildAction, Learner
from .simulator import Simulator

#: A number beyond this is an explosion, not a value to learn (the executor's limit on rewards too).
LIMIT = 1e12

if TYPE_CHECKING:  # pragma: no cover
    from .registry import Registry


@dataclass
class BuildContext:
    """What a component factory gets to compile itself against.

    ``names`` are the state variables, derived features and task parameters an
    expression may use; ``base_dir`` the hierarchy file's folder (relative paths
    start there); ``registry`` every registered component (e.g. to find a policy).
    """

    simulator: Simulator
    names: dict[str, Slot]
    task: str
    base_dir: Path
    registry: Registry

    def compile(self, text: Any) -> Callable[[tuple, tuple], Any]:
        fn, _ = compile_expr(text, self.names, self.simulator.functions())
        return fn


@dataclass
class ChildSpec:
    """One entry of a composite task's children list, compiled."""

    node: Node
    slot: int
    #: One function per child parameter, f(s, p) -> value; None for the domain parameter.
    bindings: list
    #: The index of the parameter that ranges over a domain, and the domain f(s, p) -> values.
    domain_param: int | None = None
    domain: Callable | None = None
    abstraction: Callable | None = None
    location: Location | None = None


@dataclass
class Node:
    """A task of the hierarchy: primitive, composite or behaviour-driven."""

    name: str
    kind: str  # "primitive", "composite" or "behaviour"
    params: tuple[str, ...] = ()
    children: list[ChildSpec] = field(default_factory=list)
    termination: Callable | None = None
    abstraction: Callable = lambda s, p: ()
    rewards: list = field(default_factory=list)
    action: int | None = None
    args: Callable | None = None
    learner: Learner | None = None
    behaviour: Any = None
    doc: str = ""
    location: Location | None = None
    learner_name: str = ""
    learner_params: dict = field(default_factory=dict)
    #: The registered factory that built ``learner`` (the trainer builds a fresh one to restore a snapshot).
    learner_factory: Callable | None = None
    hierarchy: Hierarchy | None = None
    _static: list | None = None
    _all_static: bool = False
    _static_list: list | None = None
    _live_specs: dict | None = None

    def terminated(self, s: tuple, p: tuple) -> bool:
        return self.termination is not None and bool(self.termination(s, p))

    def pseudo_reward(self, s: tuple, p: tuple) -> float:
        """R~_i(s): the task's pseudo-rewards at a terminal state; a NaN or an infinity is refused, not learned."""
        if not self.rewards:
            return 0.0
        total = sum(r(s, p) for r in self.rewards)
        if not -LIMIT < total < LIMIT:
            where = self.hierarchy.describe_state(s) if self.hierarchy is not None else str(s)
            raise SimulationError(
                f"task '{self.name}': its pseudo-reward at {where} (parameters {p}) is {total}; a learner stores "
                f"no NaN, infinity or value beyond ±{LIMIT:g}"
            )
        return total

    def rebound(self, s: tuple, p: tuple, child: Node, cp: tuple) -> bool:
        """Whether this task, called with ``p``, would no longer bind ``child`` to ``cp`` in ``s``.

        A child's parameters are bound when it is called (``T: destination``);
        when the state changes what they bind to (a passenger who changes
        their mind), the call is for a goal the parent no longer has, and it
        ends as if its termination held. Only children bound by expressions
        alone are checked: a domain (``{domain: adjacent_nodes}``) offers a
        choice, not a goal that can change.
        """
        specs = self._live_specs.get(child.name) if self._live_specs is not None else self._find_live_specs(child.name)
        if not specs:
            return False
        return all(tuple(b(s, p) for b in spec.bindings) != cp for spec in specs)

    def _find_live_specs(self, name: str) -> list[ChildSpec] | None:
        live: dict[str, list[ChildSpec] | None] = {}
        for spec in self.children:
            n = spec.node.name
            if not spec.node.params or spec.node.kind == "primitive":
                continue
            if spec.domain is not None or n in live and live[n] is None:
                live[n] = None
                continue
            live.setdefault(n, [])
            live[n].append(spec)  # type: ignore[union-attr]
        self._live_specs = live
        return live.get(name)

    def child_actions(self, s: tuple, p: tuple) -> list[ChildAction]:
        """The executable children at s: bound, expanded over domains, not terminated."""
        static = self._static
        if static is None:
            static = self._static = [_static_action(spec) for spec in self.children]
            self._all_static = all(a is not None and a.node.kind == "primitive" for a in static)
        if self._all_static:
            return self._static_list or self._make_static_list()
        out = []
        for spec, fixed in zip(self.children, static):
            if fixed is not None:
                if fixed.node.kind == "primitive" or not fixed.node.terminated(s, ()):
                    out.append(fixed)
                continue
            values = [None if b is None else b(s, p) for b in spec.bindings]
            if spec.domain is None:
                cp = tuple(values)
                if spec.node.kind != "primitive" and spec.node.terminated(s, cp):
                    continue
                out.append(ChildAction(spec.node, cp, (spec.slot,) + cp, spec.slot))
                continue
            assert spec.domain_param is not None
            for v in spec.domain(s, p):
                values[spec.domain_param] = v
                cp = tuple(values)
                if spec.node.kind != "primitive" and spec.node.terminated(s, cp):
                    continue
                out.append(ChildAction(spec.node, cp, (spec.slot,) + cp, spec.slot))
        return out

    def nodes_below(self) -> list[Node]:
        """Every task below this one, each once."""
        out: list[Node] = []
        stack = [spec.node for spec in self.children]
        while stack:
            n = stack.pop()
            if all(n is not m for m in out):
                out.append(n)
                stack.extend(spec.node for spec in n.children)
        return out

    def learners_below(self) -> list[Learner | None]:
        """The learner of every task below this one, each once (None for a task without one)."""
        out: list[Learner | None] = []
        for n in self.nodes_below():
            if all(n.learner is not b for b in out):
                out.append(n.learner)
        return out

    def _make_static_list(self) -> list[ChildAction]:
        self._static_list = list(self._static or ())
        return self._static_list


def _static_action(spec: ChildSpec) -> ChildAction | None:
    """A child without parameters is the same ChildAction in every state."""
    if spec.node.params:
        return None
    return ChildAction(spec.node, (), (spec.slot,), spec.slot)


@dataclass
class Hierarchy:
    """A built hierarchy: nodes, root, simulator, derived features, settings."""

    name: str
    path: Path
    nodes: dict[str, Node]
    root: Node
    simulator: Simulator
    simulator_name: str
    simulator_params: dict
    derived: list  # [(name, f(s, p))]
    variable_names: list[str]
    training: dict
    raw: Any  # the (overridden) YAML data
    #: The configuration as built (plain data): every component as {name, params} with all its parameters,
    #: path parameters absolute. A run folder's config.yaml; see :mod:`hrlkit.artifact`.
    resolved: Any = None
    #: The key paths in ``resolved`` of the parameters that name files.
    file_params: list = field(default_factory=list)
    #: What the learners of this hierarchy share, by a key of their own (e.g. RAR's gain and reward rates).
    shared: dict = field(default_factory=dict)
    #: Grows whenever a learner that tracks versions changes (Learner.changed): what was computed from the
    #: learned values at one epoch holds until the next.
    epoch: int = 0

    def augment(self, state: tuple) -> tuple:
        """Append the derived features to a simulator state."""
        for _, f in self.derived:
            state = state + (f(state, ()),)
        return state

    def determined_by(self, reads: frozenset[int] | None, by: frozenset[int] | None) -> bool:
        """Whether what reads the state indices ``reads`` is fixed once the indices ``by`` are.

        A derived feature outside ``by`` counts by what it reads in turn. None (not known) is never fixed.
        """
        if reads is None or by is None:
            return False
        first = len(self.variable_names) - len(self.derived)  # the names hold the derived features last
        todo, seen = list(reads), set()
        while todo:
            i = todo.pop()
            if i in by or i in seen:
                continue
            seen.add(i)
            if not first <= i < first + len(self.derived):
                return False
            inner = reads_of(self.derived[i - first][1])
            if inner is None:
                return False
            todo.extend(inner)
        return True

    def describe_state(self, s: tuple) -> str:
        """A state for people: {variable=value, ...}, derived features included."""
        names = self.variable_names + [n for n, _ in self.derived]
        return "{" + ", ".join(f"{n}={v}" for n, v in zip(names, s)) + "}"

    def learners(self) -> list[Learner]:
        """Every learner of the hierarchy, in task order."""
        return [n.learner for n in self.nodes.values() if n.learner is not None]

    def greedy_is_markov(self) -> bool:
        """Whether every learner's greedy choice is a function of (state, call stack), without memory of its call.

        Only then does a greedy episode that comes back to a (state, stack) it was in loop for ever.
        """
        return all(
            n.learner is not None and n.learner.greedy_is_markov for n in self.nodes.values() if n.kind == "composite"
        )


def identity_abstraction(n_state: int, n_params: int) -> Callable[[tuple, tuple], tuple]:
    fn = (lambda s, p: s + p) if n_params else (lambda s, p: s)
    fn.state_part = lambda s: s  # type: ignore[attr-defined]  # see variables_abstraction
    return fn


def tuple_getter(indices: list[int]) -> Callable[[tuple], tuple]:
    """f(t) -> tuple(t[i] for i in indices), done in C by operator.itemgetter."""
    if not indices:
        return lambda t: ()
    if len(indices) == 1:
        i = indices[0]
        return lambda t: (t[i],)
    return operator.itemgetter(*indices)


def variables_abstraction(slots: list[Slot]) -> Callable[[tuple, tuple], tuple]:
    """Z(s, p): the listed variables, then the listed parameters.

    The returned function carries ``state_part(s)``, the variables alone, so
    a learner can share what it knows across the task's parameter values.
    """
    state = tuple_getter([s.index for s in slots if s.where == "state"])
    params = [s.index for s in slots if s.where == "param"]
    if not params:
        fn = lambda s, p: state(s)  # noqa: E731
    else:
        param = tuple_getter(params)
        fn = lambda s, p: state(s) + param(p)  # noqa: E731
    fn.state_part = state  # type: ignore[attr-defined]  # a plain function: the hot path calls it every step
    return set_reads(fn, [s.index for s in slots if s.where == "state"])


def _union_reads(fns: list) -> frozenset[int] | None:
    """What the functions read together; None if any of them declares nothing."""
    out: set[int] = set()
    for fn in fns:
        r = reads_of(fn)
        if r is None:
            return None
        out |= r
    return frozenset(out)


def offer_reads(node: Node) -> frozenset[int] | None:
    """The state indices that decide which children ``node`` offers at a state (None: not known)."""
    fns: list = [node.termination] if node.termination is not None else []
    for spec in node.children:
        fns += [b for b in spec.bindings if b is not None]
        if spec.domain is not None:
            fns.append(spec.domain)
        if spec.node.kind != "primitive" and spec.node.termination is not None:
            fns.append(spec.node.termination)
    return _union_reads(fns)


#: At most this many combinations of values are tried to prove that a task never has a choice.
CHOICE_PROOF_LIMIT = 100_000


def never_chooses(node: Node) -> bool:
    """Whether ``node`` (a task without parameters) offers at most one child in every state where it runs.

    Proven by trying every combination of the values its offers read (each
    a discrete variable with a known range, at most CHOICE_PROOF_LIMIT
    combinations; the other variables cannot change the offers). False
    where that cannot be shown, which is always safe to assume.
    """
    h = node.hierarchy
    reads = offer_reads(node)
    if h is None or node.params or reads is None:
        return False
    variables = list(h.simulator.variables)
    base: set[int] = set()
    todo = list(reads)
    while todo:  # derived features by what they read
        i = todo.pop()
        if i < len(variables):
            base.add(i)
            continue
        inner = reads_of(h.derived[i - len(variables)][1])
        if inner is None:
            return False
        todo.extend(inner)
    ranges, count = [], 1
    for i in sorted(base):
        v = variables[i]
        if not v.discrete or v.size() is None:
            return False
        values = [False, True] if v.kind == "bool" else list(range(int(v.low or 0), int(v.high or 0) + 1))
        ranges.append((i, values))
        count *= len(values)
        if count > CHOICE_PROOF_LIMIT:
            return False
    fill = [False if v.kind == "bool" else (v.low if v.low is not None else 0) for v in variables]
    states: list[list] = [list(fill)]
    for i, values in ranges:
        states = [st[:i] + [x] + st[i + 1 :] for st in states for x in values]
    try:
        for st in states:
            s = h.augment(tuple(st))
            if not node.terminated(s, ()) and len(node.child_actions(s, ())) > 1:
                return False
    except Exception:  # a combination no real state has (a derived feature that cannot be computed there)
        return False
    return True


def choice_reads(node: Node) -> frozenset[int] | None:
    """The state indices that decide what ``node`` offers at a state and what its children are worth there.

    What it offers (:func:`offer_reads`), its pseudo-rewards, each child's slot
    abstraction and each child's value (``Learner.value_reads``). None where
    any of them is plugin code that declares nothing.
    """
    offers = offer_reads(node)
    if offers is None:
        return None
    out = set(offers)
    for spec in node.children:
        learner = spec.node.learner
        value = learner.value_reads() if learner is not None else None
        if value is None:
            return None
        out |= value
    rest = _union_reads(list(node.rewards) + [spec.abstraction for spec in node.children if spec.abstraction])
    return None if rest is None else frozenset(out | rest)
