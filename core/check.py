"""Are a hierarchy's state abstractions safe? Dietterich's conditions, tested on the simulator.

A value keyed by an abstraction is right only if what it stands for does not
depend on the variables the abstraction drops (Dietterich 2000, §4):

* **Leaf irrelevance** — a primitive task's value V(a, z) is its expected
  reward, so two states with the same abstract state z must give the same
  expected reward. ``abstraction: []`` on a primitive is safe only where its
  reward does not depend on the state.
* **Result distribution irrelevance** — a composite task's completion
  C(i, z, a) of a primitive child a is the value of where a leads, so two
  states with the same z must lead, with the same probabilities, to the same
  abstract results (what the task's own values and its children's read of the
  next state, or its end and pseudo-reward).

Where the simulator offers a transition model (:meth:`Simulator.model`) both
are checked exactly on every reachable state. Elsewhere the hierarchy is run
with uniformly random choices for ``samples`` steps and the visited states
are compared: on a deterministic simulator one sample per state and action
decides; on a stochastic one a reward difference counts only when two states'
sampled rewards never overlap (at least two samples each), and results are not
compared. A finding is a warning, not a proof, and a clean check is a
necessary condition only: children that are tasks are not followed.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import Location
from .hierarchy import Hierarchy, Node
from .yamlio import where

#: Two expected rewards or probabilities closer than this are the same.
TOLERANCE = 1e-9
#: Model states beyond this: sample instead.
MODEL_LIMIT = 200_000


@dataclass(frozen=True)
class Finding:
    """One unsafe abstraction: where it is written and what was seen."""

    location: Location | None
    task: str
    message: str

    def __str__(self) -> str:
        return f"{self.location}: warning: {self.message}" if self.location else f"warning: {self.message}"


@dataclass
class Report:
    findings: list[Finding]
    #: What was checked: "exact model, N states" or "N sampled steps, M states".
    coverage: str


def check_abstractions(h: Hierarchy, samples: int = 20_000, seed: int = 0) -> Report:
    """Test every primitive's and every composite task's abstraction against the simulator."""
    sim = h.simulator
    sim.prepare()
    model = sim.model()
    if model is not None:
        from .exact import ModelTooLarge, reachable

        try:
            keys, _ = reachable(model, MODEL_LIMIT)
        except ModelTooLarge:
            model = None
        else:
            return _check_model(h, model, keys)
    return _check_samples(h, samples, seed)


# -- the pieces both checks share -----------------------------------------------------------------------------------


def _names(h: Hierarchy) -> list[str]:
    return list(h.variable_names)


def _differing(h: Hierarchy, s1: tuple, s2: tuple) -> list[str]:
    """The simulator variables in which two (augmented) states differ."""
    names = _names(h)
    return [names[i] for i in range(len(names)) if s1[i] != s2[i]]


def _where(h: Hierarchy, task: str, slot_name: str | None = None) -> Location | None:
    """The abstraction of ``task`` in the file (or its task, or nothing) for a message."""
    tasks = h.raw.get("tasks", {}) if isinstance(h.raw, dict) else {}
    spec = tasks.get(task)
    if isinstance(spec, dict) and "abstraction" in spec:
        return where(spec, "abstraction")
    node = h.nodes.get(task)
    return node.location if node is not None else None


def _describe(h: Hierarchy, s: tuple, names: list[str]) -> str:
    idx = {n: i for i, n in enumerate(_names(h))}
    return ", ".join(f"{n}={s[idx[n]]}" for n in names)


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _primitives(h: Hierarchy) -> list[Node]:
    return [n for n in h.nodes.values() if n.kind == "primitive" and n.action is not None and n.args is None]


def _result_class(i: Node, s2: tuple, p: tuple, done: bool) -> tuple:
    """What the task's values read of where a primitive child led: its end (and pseudo-reward) or its abstract states."""
    if done or i.terminated(s2, p):
        return ("end", round(i.pseudo_reward(s2, p), 9))
    slots = tuple((spec.abstraction or i.abstraction)(s2, p) for spec in i.children)
    return ("on", i.abstraction(s2, p), slots)


def _calls(h: Hierarchy, states: list[tuple]) -> dict[str, set[tuple]]:
    """The parameters each composite task is called with, over the given states (root: ())."""
    calls: dict[str, set[tuple]] = defaultdict(set)
    calls[h.root.name].add(())
    order = [h.root]
    seen = {h.root.name}
    k = 0
    while k < len(order):  # parents before children (the task graph has no cycles)
        node = order[k]
        k += 1
        for spec in node.children:
            if spec.node.kind == "composite" and spec.node.name not in seen:
                seen.add(spec.node.name)
                order.append(spec.node)
    for node in order:
        for p in list(calls[node.name]):
            for s in states:
                if node.terminated(s, p):
                    continue
                for a in node.child_actions(s, p):
                    if a.node.kind == "composite":
                        calls[a.node.name].add(a.params)
    return calls


# -- with a model: exact -------------------------------------------------------------------------------------------


def _check_model(h: Hierarchy, model: Any, keys: list) -> Report:
    findings: list[Finding] = []
    live = [k for k in keys if not model.terminal(k)]
    seen = {k: h.augment(tuple(model.observe(k))) for k in keys}
    prims = _primitives(h)
    # Leaf irrelevance: the expected reward of each primitive, grouped by its abstract state.
    for a in prims:
        groups: dict[Any, tuple[float, tuple]] = {}
        for k in live:
            s = seen[k]
            r = sum(prob * rew for prob, _, rew, _ in model.outcomes(k, a.action))
            z = a.abstraction(s, ())
            if z not in groups:
                groups[z] = (r, s)
                continue
            r0, s0 = groups[z]
            if abs(r - r0) > TOLERANCE * max(1.0, abs(r0)):
                findings.append(_leaf(h, a, s0, s, r0, r, "states"))
                break
    # Result distribution irrelevance, one primitive step, per composite task and the parameters it is called with.
    calls = _calls(h, [seen[k] for k in live])
    for name, params in calls.items():
        i = h.nodes[name]
        bad = False
        for spec in i.children:
            if bad or spec.node.kind != "primitive" or spec.node.action is None or spec.node.args is not None:
                continue
            for p in sorted(params, key=repr):
                groups2: dict[Any, tuple[dict, tuple]] = {}
                for k in live:
                    s = seen[k]
                    if i.terminated(s, p):
                        continue
                    z = (spec.abstraction or i.abstraction)(s, p)
                    dist: dict = defaultdict(float)
                    for prob, k2, _, done in model.outcomes(k, spec.node.action):
                        dist[_result_class(i, seen.get(k2) or h.augment(tuple(model.observe(k2))), p, done)] += prob
                    if z not in groups2:
                        groups2[z] = (dist, s)
                        continue
                    d0, s0 = groups2[z]
                    if any(abs(d0.get(c, 0.0) - dist.get(c, 0.0)) > TOLERANCE for c in set(d0) | set(dist)):
                        findings.append(_result(h, i, spec.node, p, s0, s))
                        bad = True
                        break
                if bad:
                    break
    return Report(findings, f"exact model, {len(keys)} states")


# -- without one: sampled --------------------------------------------------------------------------------------------


def _check_samples(h: Hierarchy, samples: int, seed: int) -> Report:
    sim = h.simulator
    rng = np.random.default_rng(seed)
    # (task, abstract state) -> {state: [rewards]}; (task, params, slot, abstract state) -> {state: result}.
    rewards: dict[tuple, dict[tuple, list[float]]] = defaultdict(lambda: defaultdict(list))
    results: dict[tuple, dict[tuple, set]] = defaultdict(lambda: defaultdict(set))
    steps = 0
    states: set[tuple] = set()
    while steps < samples:
        s = h.augment(tuple(sim.reset(rng)))
        stack: list[tuple[Node, tuple, Any]] = []  # (composite, params, slot spec of the child running)
        node, p = h.root, ()
        for _ in range(sim.max_steps):
            if node.kind == "composite" and not node.terminated(s, p):
                options = [a for a in node.child_actions(s, p) if a.node.kind != "behaviour"]
                if not options:
                    break
                a = options[int(rng.integers(len(options)))]
                stack.append((node, p, node.children[a.slot]))
                node, p = a.node, a.params
                continue
            if node.kind != "primitive" or node.action is None:
                break  # a terminated task or one driven by a behaviour: the episode's sample ends here
            args = node.args(s, p) if node.args is not None else None
            s2_raw, r, done, _ = sim.step(node.action, args)
            s2 = h.augment(tuple(s2_raw))
            steps += 1
            states.add(s)
            if node.args is None:
                rewards[(node.name, node.abstraction(s, ()))][s].append(float(r))
            parent, pp, spec = stack[-1]
            if node.args is None:
                z = (spec.abstraction or parent.abstraction)(s, pp)
                results[(parent.name, pp, spec.slot, z)][s].add(_result_class(parent, s2, pp, done))
            s = s2
            if done:
                break
            # Return from every task that has ended, then choose again from the lowest one still running.
            node, p = parent, pp
            stack.pop()
            while stack and node.terminated(s, p):
                node, p, _ = stack.pop()
            if node.terminated(s, p):
                break
    findings = _sampled_leaves(h, rewards, sim.deterministic)
    if sim.deterministic:
        findings += _sampled_results(h, results)
    return Report(findings, f"{steps} sampled steps of random choices, {len(states)} states")


def _sampled_leaves(h: Hierarchy, rewards: dict, deterministic: bool) -> list[Finding]:
    findings, flagged = [], set()
    for (task, _z), per_state in rewards.items():
        if task in flagged:
            continue
        items = list(per_state.items())
        for (s1, r1), (s2, r2) in zip(items, items[1:]):
            if deterministic:
                differ = abs(np.mean(r1) - np.mean(r2)) > TOLERANCE * max(1.0, abs(np.mean(r1)))
            else:
                differ = len(r1) >= 2 and len(r2) >= 2 and (max(r1) < min(r2) or max(r2) < min(r1))
            if differ:
                findings.append(_leaf(h, h.nodes[task], s1, s2, float(np.mean(r1)), float(np.mean(r2)), "sampled states"))
                flagged.add(task)
                break
    return findings


def _sampled_results(h: Hierarchy, results: dict) -> list[Finding]:
    findings, flagged = [], set()
    for (task, p, slot, _z), per_state in results.items():
        if task in flagged:
            continue
        items = list(per_state.items())
        for (s1, c1), (s2, c2) in zip(items, items[1:]):
            if c1 != c2:
                i = h.nodes[task]
                findings.append(_result(h, i, i.children[slot].node, p, s1, s2))
                flagged.add(task)
                break
    return findings


# -- the messages ---------------------------------------------------------------------------------------------------


def _leaf(h: Hierarchy, a: Node, s1: tuple, s2: tuple, r1: float, r2: float, how: str) -> Finding:
    names = _differing(h, s1, s2)
    dropped = ", ".join(f"'{n}'" for n in names) or "a variable"
    return Finding(
        _where(h, a.name),
        a.name,
        f"task '{a.name}' abstraction drops {dropped}, but its reward depends on it ({_fmt(r1)} vs {_fmt(r2)} in "
        f"{how} {_describe(h, s1, names)} and {_describe(h, s2, names)}); keep what the reward reads in its "
        f"abstraction",
    )


def _result(h: Hierarchy, i: Node, child: Node, p: tuple, s1: tuple, s2: tuple) -> Finding:
    names = _differing(h, s1, s2)
    dropped = ", ".join(f"'{n}'" for n in names) or "a variable"
    called = f" (called with {p})" if p else ""
    return Finding(
        _where(h, i.name),
        i.name,
        f"task '{i.name}'{called} abstraction drops {dropped}, but where its child '{child.name}' leads depends on it "
        f"(from {_describe(h, s1, names)} and from {_describe(h, s2, names)} the results differ); its completion "
        f"values would mix the two",
    )
