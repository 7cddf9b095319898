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

from .errors import HrlkitError, Location, RunError
from .hierarchy import Hierarchy, Node
from .yamlio import where

#: Two expected rewards or probabilities closer than this are the same.
TOLERANCE = 1e-9
#: Model states beyond this: sample instead.
MODEL_LIMIT = 200_000
#: Steps of random play of the check ``hrlkit run`` makes before training (``--no-check`` skips it).
QUICK_SAMPLES = 2000
#: Sampled episodes are cut here: many short walks from random starts cover more than a few long ones.
EPISODE_STEPS = 100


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
    #: How many states were checked (0: nothing could be, e.g. every choice leads to a behaviour).
    states: int = 0


def check_file(path: str, overrides: list[str] | None = None, samples: int = 20_000, seed: int = 0) -> Report:
    """``hrlkit check FILE``: load the hierarchy (without learners' training) and check its abstractions."""
    from .loader import load_hierarchy

    return check_abstractions(load_hierarchy(path, overrides), samples, seed)


def check_abstractions(h: Hierarchy, samples: int = 20_000, seed: int = 0) -> Report:
    """Test every primitive's and every composite task's abstraction against the simulator.

    The simulator and the hierarchy's expressions are plugin code: anything they raise is named in one
    :class:`~hrlkit.errors.RunError`.
    """
    try:
        return _check(h, samples, seed)
    except HrlkitError as exc:  # an expression or the simulator failed in a state the check reached
        raise RunError(f"while the abstractions were checked: {exc}") from None
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        raise RunError(
            f"hrlkit check: simulator '{h.simulator_name}' (or an expression of the hierarchy) failed while the "
            f"abstractions were checked: {type(exc).__name__}: {exc}"
        ) from None


def _check(h: Hierarchy, samples: int, seed: int) -> Report:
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


def _where(h: Hierarchy, task: str) -> Location | None:
    """The abstraction of ``task`` in the file (or its task, or nothing) for a message."""
    tasks = h.raw.get("tasks", {}) if isinstance(h.raw, dict) else {}
    spec = tasks.get(task)
    if isinstance(spec, dict) and "abstraction" in spec:
        return where(spec, "abstraction")
    node = h.nodes.get(task)
    return node.location if node is not None else None


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _result_class(i: Node, s2: tuple, p: tuple, done: bool) -> tuple:
    """Where a primitive child led, as the task sees it: its end (and pseudo-reward), or its abstract state."""
    if done or i.terminated(s2, p):
        return ("end", round(i.pseudo_reward(s2, p), 9))
    return ("on", i.abstraction(s2, p))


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


def _reads(i: Node) -> bool:
    """Whether task i's values add its children's (then a primitive child's own abstraction keys its reward).

    A hierarchy built without learners (``hrlkit validate``'s kind) still knows each learner's class.
    """
    learner = i.learner if i.learner is not None else i.learner_factory
    return learner is None or bool(getattr(learner, "reads_child_values", True))


def _reward_key(i: Node, spec: Any, a: Node, s: tuple, p: tuple, pa: tuple = ()) -> tuple:
    """What the reward of primitive child a (parameters pa) is stored under: V(a, z_a) under a MAXQ parent, else
    the parent's Q(z, a)."""
    if _reads(i):
        return ("leaf", a.name, a.abstraction(s, pa))
    return ("slot", i.name, spec.slot, pa, (spec.abstraction or i.abstraction)(s, p))


def _primitive_children(i: Node) -> list:
    return [c for c in i.children if c.node.kind == "primitive" and c.node.action is not None and c.node.args is None]


def _check_model(h: Hierarchy, model: Any, keys: list) -> Report:
    findings: list[Finding] = []
    live = [k for k in keys if not model.terminal(k)]
    seen = {k: h.augment(tuple(model.observe(k))) for k in keys}
    calls = _calls(h, [seen[k] for k in live])
    rewards: dict[tuple, tuple[float, tuple]] = {}  # reward key -> (expected reward, (state, params)) seen first
    flagged: set[str] = set()
    for name, params in calls.items():
        i = h.nodes[name]
        for spec in _primitive_children(i):
            a = spec.node
            results: dict[Any, tuple[dict, tuple]] = {}  # across parameters: a value keyed without T mixes them
            for p in sorted(params, key=repr):
                for k in live:
                    s = seen[k]
                    if i.terminated(s, p):
                        continue  # the task is not running here: nothing it stores is about this state
                    outs = model.outcomes(k, a.action)
                    # Leaf irrelevance: the expected reward, grouped by what it is stored under.
                    key = _reward_key(i, spec, a, s, p)
                    r = sum(prob * rew for prob, _, rew, _ in outs)
                    who = a if key[0] == "leaf" else i
                    here = (s, () if who is a else p)
                    if key not in rewards:
                        rewards[key] = (r, here)
                    elif abs(r - (r0 := rewards[key][0])) > TOLERANCE * max(1.0, abs(r0)) and who.name not in flagged:
                        findings.append(_leaf(h, who, a, rewards[key][1], here, r0, r, "states"))
                        flagged.add(who.name)
                    # Result distribution irrelevance, one primitive step.
                    if i.name in flagged:
                        continue
                    z = (spec.abstraction or i.abstraction)(s, p)
                    dist: dict = defaultdict(float)
                    for prob, k2, _, done in outs:
                        s2 = seen.get(k2) or h.augment(tuple(model.observe(k2)))
                        dist[_result_class(i, s2, p, done)] += prob
                    if z not in results:
                        results[z] = (dist, (s, p))
                        continue
                    d0, pt0 = results[z]
                    if any(abs(d0.get(c, 0.0) - dist.get(c, 0.0)) > TOLERANCE for c in set(d0) | set(dist)):
                        findings.append(_result(h, i, a, pt0, (s, p)))
                        flagged.add(i.name)
    return Report(findings, f"exact model, {len(keys)} states", len(keys))


# -- without one: sampled --------------------------------------------------------------------------------------------


def _check_samples(h: Hierarchy, samples: int, seed: int) -> Report:
    sim = h.simulator
    rng = np.random.default_rng(seed)
    # reward key + (parent,) -> {(state, params): [rewards]}; (task, slot, child params, abstract state) ->
    # {(state, params): results}.
    rewards: dict[tuple, dict[tuple, list[float]]] = defaultdict(lambda: defaultdict(list))
    results: dict[tuple, dict[tuple, set]] = defaultdict(lambda: defaultdict(set))
    steps = episodes = 0
    states: set[tuple] = set()
    while steps < samples and episodes < samples:  # an episode may take no step a random choice can make
        episodes += 1
        s = h.augment(tuple(sim.reset(rng)))
        stack: list[tuple[Node, tuple, Any, Any]] = []  # (composite, params, slot spec, key of the child running)
        node, p = h.root, ()
        stuck: set[tuple] = set()  # (state, task, child) that led nowhere: not chosen again from there
        for _ in range(min(sim.max_steps, EPISODE_STEPS)):
            if node.kind == "composite" and not node.terminated(s, p):
                options = [
                    a
                    for a in node.child_actions(s, p)
                    if a.node.kind != "behaviour" and (s, node.name, a.key) not in stuck
                ]
                if not options:
                    break
                a = options[int(rng.integers(len(options)))]
                stack.append((node, p, node.children[a.slot], a.key))
                node, p = a.node, a.params
                continue
            if node.kind != "primitive" or node.action is None:
                break  # a terminated task or one driven by a behaviour: the episode's sample ends here
            args = node.args(s, p) if node.args is not None else None
            s2_raw, r, done, _ = sim.step(node.action, args)
            s2 = h.augment(tuple(s2_raw))
            steps += 1
            states.add(s)
            parent, pp, spec, chosen = stack[-1]
            if s2 == s:
                stuck.add((s, parent.name, chosen))
            rewards[_reward_key(parent, spec, node, s, pp, p) + (parent.name,)][(s, p)].append(float(r))
            z = (spec.abstraction or parent.abstraction)(s, pp)
            results[(parent.name, spec.slot, p, z)][(s, pp)].add(_result_class(parent, s2, pp, done))
            s = s2
            if done:
                break
            # Return from every task that has ended, then choose again from the lowest one still running.
            node, p = parent, pp
            stack.pop()
            while stack and node.terminated(s, p):
                node, p, _, _ = stack.pop()
            if node.terminated(s, p):
                break
    findings = _sampled_leaves(h, rewards, sim.deterministic)
    if sim.deterministic:
        findings += _sampled_results(h, results)
    return Report(findings, f"{steps} sampled steps of random choices, {len(states)} states", len(states))


def _sampled_leaves(h: Hierarchy, rewards: dict, deterministic: bool) -> list[Finding]:
    findings, flagged = [], set()
    for key, per_point in rewards.items():
        parent = h.nodes[key[-1]]
        a = h.nodes[key[1]] if key[0] == "leaf" else parent.children[key[2]].node
        who = a if key[0] == "leaf" else parent
        if who.name in flagged:
            continue
        (pt1, r1), *rest = per_point.items()
        for pt2, r2 in rest:
            if deterministic:
                differ = abs(np.mean(r1) - np.mean(r2)) > TOLERANCE * max(1.0, abs(np.mean(r1)))
            else:
                differ = len(r1) >= 2 and len(r2) >= 2 and (max(r1) < min(r2) or max(r2) < min(r1))
            if differ:
                mean1, mean2 = float(np.mean(r1)), float(np.mean(r2))
                findings.append(_leaf(h, who, a, pt1, pt2, mean1, mean2, "sampled states"))
                flagged.add(who.name)
                break
    return findings


def _sampled_results(h: Hierarchy, results: dict) -> list[Finding]:
    findings, flagged = [], set()
    for (task, slot, _pa, _z), per_point in results.items():
        if task in flagged:
            continue
        (pt1, c1), *rest = per_point.items()
        for pt2, c2 in rest:
            if c1 != c2:
                i = h.nodes[task]
                findings.append(_result(h, i, i.children[slot].node, pt1, pt2))
                flagged.add(task)
                break
    return findings


# -- the messages ---------------------------------------------------------------------------------------------------


def _apart(h: Hierarchy, node: Node, pt1: tuple, pt2: tuple) -> tuple[str, str, str]:
    """What differs between two (state, parameters) points of a task: the names, and each point's values."""
    names = _names(h) + list(node.params)
    v1, v2 = (
        tuple(pt1[0][: len(h.variable_names)]) + tuple(pt1[1]),
        tuple(pt2[0][: len(h.variable_names)]) + tuple(pt2[1]),
    )
    idx = [j for j in range(len(names)) if v1[j] != v2[j]]
    dropped = ", ".join(f"'{names[j]}'" for j in idx) or "a variable"
    return (
        dropped,
        ", ".join(f"{names[j]}={v1[j]}" for j in idx),
        ", ".join(f"{names[j]}={v2[j]}" for j in idx),
    )


def _leaf(h: Hierarchy, who: Node, a: Node, pt1: tuple, pt2: tuple, r1: float, r2: float, how: str) -> Finding:
    dropped, at1, at2 = _apart(h, who, pt1, pt2)
    whose = "its reward" if who is a else f"the reward of its child '{a.name}'"
    return Finding(
        _where(h, who.name),
        who.name,
        f"task '{who.name}' abstraction drops {dropped}, but {whose} depends on it ({_fmt(r1)} vs {_fmt(r2)} in "
        f"{how} {at1} and {at2}); keep what the reward reads in the abstraction",
    )


def _result(h: Hierarchy, i: Node, child: Node, pt1: tuple, pt2: tuple) -> Finding:
    dropped, at1, at2 = _apart(h, i, pt1, pt2)
    return Finding(
        _where(h, i.name),
        i.name,
        f"task '{i.name}' abstraction drops {dropped}, but where its child '{child.name}' leads depends on it "
        f"(from {at1} and from {at2} the results differ); its completion values would mix the two",
    )
