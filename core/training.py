"""The training loop: episodes, greedy evaluations, metrics and checkpoints.

``Trainer(hierarchy, run)`` trains until the budget in the hierarchy's
``training`` section is spent, evaluates the greedy policy every
``eval_every_steps`` primitive steps, appends one metrics row per episode
and checkpoints every ``checkpoint_every_episodes``. Everything random
comes from one seeded generator, whose state is checkpointed, so a resumed
run continues exactly as an uninterrupted one would.

Black-box learners (:class:`~hrlkit.learner.BlackBoxLearner`, e.g. active policy search)
learn from whole evaluations rather than from steps: the trainer then hands
the loop to them, one batch of trials at a time (see :meth:`Trainer.train`),
records one metrics row per trial, checkpoints after every batch, and ends
with an evaluation of the best policy found.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import RunError, SimulationError
from .exact import ModelTooLarge, evaluate_exactly, policy_is_markov
from .executor import Executor
from .hierarchy import Hierarchy
from .learner import BlackBoxLearner
from .rollback import Rollback

METRIC_COLUMNS = (
    "episode",
    "primitive_steps",
    "sim_seconds",
    "wall_seconds",
    "return",
    "eval_return",
    "eval_completed",
)
#: The columns of hrlkit 0.1's metrics.csv (a run of it can still be resumed).
LEGACY_METRIC_COLUMNS = METRIC_COLUMNS[:-1]


@dataclass
class Progress:
    """Counters of a run, all checkpointed."""

    episode: int = 0
    steps: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    next_eval: int = 0
    last_eval: float | None = None
    steps_to_optimal: int | None = None
    sim_seconds_to_optimal: float | None = None
    evaluations: int = 0
    holding: int = 0  # evaluations in a row at the optimum, the last one included
    rows: list = field(default_factory=list)  # metrics rows not yet written


def evaluate(hierarchy: Hierarchy, settings: dict, episodes: int | None = None, record: int = 0) -> dict:
    """Greedy evaluation: mean return over the start states (or sampled starts).

    Runs without learning and with its own generator, so evaluating never
    changes a training run. ``record`` keeps the state sequence of that many
    episodes (for route plots). ``gain`` is the reward per simulated second
    over all episodes; on a continuing simulator it is the measure: the
    episodes are ``eval_episodes`` (default 10) greedy rollouts of
    ``eval_horizon`` steps from sampled starts.
    """
    sim = hierarchy.simulator
    continuing = sim.continuing
    # Exact on the model unless routes are wanted or a number of rollouts was asked for (hrlkit evaluate --episodes).
    if not record and not episodes and settings.get("eval_exact", True):
        exact = _evaluate_on_model(hierarchy, settings)
        if exact is not None:
            return exact
    if continuing:
        ex = Executor(hierarchy, settings.get("eval_horizon", 2000))
    else:
        ex = Executor(hierarchy, settings.get("eval_max_steps") or settings.get("max_steps_per_episode"))
    rng = np.random.default_rng(settings.get("eval_seed", 12345))
    starts = sim.start_states() if not episodes and not settings.get("eval_episodes") and not continuing else None
    returns: list[float] = []
    routes: list = []
    steps, seconds, completed = 0, 0.0, 0
    plan: list[tuple | None]
    if continuing:
        plan = [None] * (episodes or settings.get("eval_episodes") or 10)
    elif starts is not None:
        plan = [s for s in starts for _ in range(settings.get("eval_repeats", 1))]
    else:
        plan = [None] * (episodes or settings.get("eval_episodes") or 100)
    cut: list[dict] = []
    optima: list[float | None] = []
    for i, start in enumerate(plan):
        ex.record_route = i < record
        try:
            res = ex.run_episode(rng, learn=False, start=start)
        except SimulationError as exc:
            raise SimulationError(f"evaluation episode {i + 1} (the learners are unchanged), {exc}") from None
        returns.append(res.ret)
        steps += res.steps
        seconds += res.sim_seconds
        completed += res.terminated
        if res.route is not None:
            routes.append(res.route)
        if res.cut is not None and not continuing:
            cut.append({"episode": i + 1, "start": sim.state_dict(res.start or ()), "tasks": list(res.cut)})
        if starts is None and not continuing and (not optima or optima[-1] is not None):
            optima.append(sim.optimal_return_from(res.start or ()))
    out = {
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "episodes": len(returns),
        "completed": completed,
        "steps": steps,
        "sim_seconds": seconds,
        "gain": float(np.sum(returns) / seconds) if seconds > 0.0 else None,
        "routes": routes,
        "cut": cut,
        # A stochastic world's mean return is an estimate: its 95 % interval (normal approximation).
        "ci95": None if sim.deterministic else float(1.96 * np.std(returns) / np.sqrt(len(returns))),
        # The yardstick of these very episodes: the optimum over the start states they began in.
        "optimal_return": optimum_of_starts(sim, starts, optima) if not continuing else None,
    }
    return out


def _evaluate_on_model(hierarchy: Hierarchy, settings: dict) -> dict | None:
    """The greedy policy's exact expected return on the simulator's model (None: no model, or not Markov)."""
    sim = hierarchy.simulator
    model = sim.model()
    if model is None or not policy_is_markov(hierarchy):
        return None
    if sim.continuing:
        horizon = settings.get("eval_horizon", 2000)
    else:
        horizon = settings.get("eval_max_steps") or settings.get("max_steps_per_episode") or sim.max_steps
    shown = len(model.observe(model.starts[0][1])) if model.starts else len(sim.variables)
    if shown != len(sim.variables):
        raise SimulationError(
            f"simulator '{type(sim).__name__}': its model's states have {shown} values, its variables "
            f"{len(sim.variables)}; a model must describe the simulator's own states (Simulator.model)"
        )
    try:
        out = evaluate_exactly(hierarchy, model, horizon, gain=sim.continuing)
    except ModelTooLarge:
        return None  # too many states to enumerate: rollouts instead
    except SimulationError as exc:
        raise SimulationError(f"exact evaluation (the learners are unchanged): {exc}") from None
    n = len(model.starts)
    return {
        "mean_return": out["mean_return"],
        "std_return": out["std_return"],
        "episodes": n,
        "completed": out["p_completed"] * n,
        "steps": out["mean_steps"] * n,
        "sim_seconds": out["mean_steps"] * n * model.step_seconds,
        "gain": out.get("gain"),
        "routes": [],
        "cut": [{"episode": None, **c} for c in out["cut"]],
        "optimal_return": None if sim.continuing else sim.optimal_return(),
        "exact": True,
    }


def optimum_of_starts(sim: Any, starts: list | None, optima: list[float | None]) -> float | None:
    """The optimal return over the starts an evaluation used: all listed starts, or the ones it sampled."""
    if starts is not None:
        return sim.optimal_return()
    if not optima or any(v is None for v in optima):
        return None
    return float(np.mean([v for v in optima if v is not None]))


class Trainer:
    """Trains a hierarchy; reports each episode through ``on_row``."""

    def __init__(
        self,
        hierarchy: Hierarchy,
        settings: dict | None = None,
        on_row: Callable[[dict], None] | None = None,
        on_checkpoint: Callable[[Trainer], None] | None = None,
    ):
        self.h = hierarchy
        self.settings = dict(hierarchy.training if settings is None else settings)
        s = self.settings
        searchers = [n.learner for n in hierarchy.nodes.values() if isinstance(n.learner, BlackBoxLearner)]
        if len(searchers) > 1:
            raise RunError(
                "a hierarchy can train one black-box learner at a time; "
                f"found {len(searchers)} (tasks {', '.join(s.node.name for s in searchers)})"
            )
        self.searcher = searchers[0] if searchers else None
        if s.get("episodes") is None and s.get("steps") is None and self.searcher is None:
            s["episodes"] = 1000
        self.executor = Executor(hierarchy, s.get("max_steps_per_episode"))
        self.rng = np.random.default_rng(s.get("seed", 0))
        self.progress = Progress(next_eval=s.get("eval_every_steps") or 0)
        self.on_row = on_row
        self.on_checkpoint = on_checkpoint
        hierarchy.simulator.prepare()  # what only training needs (the loader skipped it)
        self.optimal = hierarchy.simulator.optimal_return()
        # A continuing simulator is judged by the greedy policy's gain (reward per second), not a return.
        self.continuing = hierarchy.simulator.continuing
        self.optimal_gain = hierarchy.simulator.optimal_gain() if self.continuing else None
        self.stopped_at_optimal = False
        self.last_evaluation: dict | None = None  # the latest greedy evaluation (for warnings)
        self.notes = hierarchy.simulator.notes()  # e.g. why the simulator gives no exact optimum
        self.final: dict | None = None  # a black-box search's final evaluation
        self.rollback = Rollback(self)  # undoes an episode the simulator broke (NaN, explosion)

    # -- budget ---------------------------------------------------------------------
    def budget_left(self) -> bool:
        s, pr = self.settings, self.progress
        if self.stopped_at_optimal:
            return False
        if s.get("episodes") is not None and pr.episode >= s["episodes"]:
            return False
        if s.get("steps") is not None and pr.steps >= s["steps"]:
            return False
        return True

    def total(self) -> tuple[int, str]:
        """The budget as (amount, unit) for a progress bar."""
        s = self.settings
        if self.searcher is not None:
            return self.searcher.total_trials(), "evaluations"
        if s.get("steps") is not None:
            return s["steps"], "steps"
        return s["episodes"], "episodes"

    # -- the loop -------------------------------------------------------------------
    def train(self, tick: Callable[[int], None] | None = None) -> Progress:
        if self.searcher is not None:
            return self.train_black_box(tick)
        pr, s = self.progress, self.settings
        every = s.get("eval_every_steps") or 0
        unit = self.total()[1]
        while self.budget_left():
            self.rollback.before_episode()
            t0 = time.perf_counter()
            try:
                res = self.executor.run_episode(self.rng, learn=True)
            except SimulationError as exc:
                raise self.rollback.undo_episode(exc) from None
            self.rollback.after_episode(res, time.perf_counter() - t0)
            pr.episode += 1
            pr.steps += res.steps
            pr.sim_seconds += res.sim_seconds
            pr.wall_seconds += time.perf_counter() - t0
            row = {
                "episode": pr.episode,
                "primitive_steps": pr.steps,
                "sim_seconds": round(pr.sim_seconds, 3),
                "wall_seconds": round(pr.wall_seconds, 4),
                "return": res.ret,
                "eval_return": "",
                "eval_completed": "",
            }
            if every and pr.steps >= pr.next_eval:
                while pr.next_eval <= pr.steps:
                    pr.next_eval += every
                row["eval_return"] = self.evaluate_now()
                row["eval_completed"] = self.completed_share()
            elif not self.budget_left():
                row["eval_return"] = self.evaluate_now()  # the final policy is always evaluated
                row["eval_completed"] = self.completed_share()
            if self.on_row:
                self.on_row(row)
            if tick:
                tick(res.steps if unit == "steps" else 1)
            if self.on_checkpoint and pr.episode % s.get("checkpoint_every_episodes", 500) == 0:
                self.on_checkpoint(self)
        return pr

    def train_black_box(self, tick: Callable[[int], None] | None = None) -> Progress:
        """The loop of a black-box learner: batches of trials until its search or the budget ends.

        ``searcher.run_trials(evaluate_policy)`` evaluates one batch of candidate
        parameters (it may call ``evaluate_policy()``: a greedy evaluation of the
        hierarchy with the current parameters, as :func:`evaluate` does) and
        returns one dict per trial: value, best (so far), episodes, steps,
        sim_seconds. Training episodes and steps count the evaluation episodes.
        """
        pr, searcher = self.progress, self.searcher
        assert searcher is not None

        def evaluate_policy() -> dict:
            out = evaluate(self.h, self.settings)
            out.pop("routes", None)
            return out

        while self.budget_left() and not searcher.search_done():
            t0 = time.perf_counter()
            trials = searcher.run_trials(evaluate_policy)
            share = (time.perf_counter() - t0) / max(len(trials), 1)
            for trial in trials:
                pr.episode += trial["episodes"]
                pr.steps += trial["steps"]
                pr.sim_seconds += trial["sim_seconds"]
                pr.wall_seconds += share
                pr.evaluations += 1
                pr.last_eval = trial["best"]
                row = {
                    "episode": pr.episode,
                    "primitive_steps": pr.steps,
                    "sim_seconds": round(pr.sim_seconds, 3),
                    "wall_seconds": round(pr.wall_seconds, 4),
                    "return": trial["value"],
                    "eval_return": round(trial["best"], 6),
                    "eval_completed": "",
                }
                if self.on_row:
                    self.on_row(row)
                if tick:
                    tick(1)
            if self.on_checkpoint:
                self.on_checkpoint(self)
        searcher.finish()
        self.final = self.final_evaluation()
        pr.last_eval = self.final["mean_return"]
        return pr

    def final_evaluation(self) -> dict:
        """Evaluate the current policy; with the simulator's own report when it offers one."""
        sim = self.h.simulator
        sim.begin_report()
        out = evaluate(self.h, self.settings)
        out.pop("routes", None)
        self.last_evaluation = out
        report = sim.report()
        if report is not None:
            out["report"] = report
        return out

    def evaluate_now(self) -> float:
        pr = self.progress
        out = evaluate(self.h, self.settings)
        out.pop("routes", None)
        self.last_evaluation = out
        value, best = self.yardstick(out)
        if self.continuing:
            slack = 0.0 if best is None else self.settings.get("gain_tolerance", 0.05) * abs(best)
        else:
            # Rollouts of a stochastic world estimate the return: optimal when the optimum is inside the interval.
            slack = self.settings.get("optimal_tolerance", 1e-6) + (out.get("ci95") or 0.0)
        pr.evaluations += 1
        pr.last_eval = value
        at_optimum = best is not None and value >= best - slack
        pr.holding = pr.holding + 1 if at_optimum else 0
        if at_optimum and pr.steps_to_optimal is None:
            pr.steps_to_optimal = pr.steps
            pr.sim_seconds_to_optimal = pr.sim_seconds
        if pr.holding >= self.settings.get("stop_after_holding", 1) and self.settings.get("stop_at_optimal"):
            self.stopped_at_optimal = True
        return round(value, 6)

    def completed_share(self) -> float | str:
        """The share of the last evaluation's episodes that ended by themselves, not at the step limit (exact: the
        probability); "" for a continuing simulator, whose rollouts always run their horizon."""
        out = self.last_evaluation
        if self.continuing or not out or not out.get("episodes"):
            return ""
        return round(min(1.0, out["completed"] / out["episodes"]), 6)

    def yardstick(self, out: dict) -> tuple[float, float | None]:
        """(what an evaluation measured, the optimum of the same thing): the gain or the mean return.

        The optimum is over the start states the evaluation used (all listed
        ones, or the sampled ones where the simulator knows the optimum from
        each); failing that, the simulator's optimum over its whole start
        distribution.
        """
        if self.continuing:
            return out["gain"], self.optimal_gain
        best = out.get("optimal_return")
        return out["mean_return"], self.optimal if best is None else best

    def warnings(self) -> list[str]:
        """What a reader of the run must not miss: a final policy far from the optimum, or one that loops."""
        out = self.last_evaluation
        if out is None:
            return []
        found = []
        cut = out.get("cut") or []
        value, best = self.yardstick(out)
        slack = self.settings.get("optimal_tolerance", 1e-6)
        if cut and value is not None and best is not None and value >= best - slack:
            cut = []  # the optimum runs into the limit as often (FrozenLake's careful detours): not a loop
        if cut:
            first = cut[0]
            shown = ", ".join(f"{k}={v}" for k, v in first["start"].items())
            if out.get("exact"):
                found.append(
                    f"from {len(cut)} of {out['episodes']} start states the greedy policy may run into the step "
                    f"limit (exact evaluation); from {shown} with chance {first['chance']:.3g}, looping in "
                    f"{' > '.join(first['tasks'])}"
                )
            else:
                found.append(
                    f"{len(cut)} of {out['episodes']} final evaluation episodes hit the step limit; episode "
                    f"{first['episode']} (start {shown}) was running {' > '.join(first['tasks'])}"
                )
        share = self.settings.get("warn_shortfall", 0.1)
        if value is not None and best is not None and math.isfinite(best) and value < best - share * abs(best):
            what = "gain" if self.continuing else "return"
            found.append(
                f"the final greedy {what} {value:.6g} falls short of the optimum {best:.6g} by more than "
                f"{share:.0%} of it (training.warn_shortfall)"
            )
        return found

    # -- persistence ------------------------------------------------------------------
    def state_dict(self) -> dict:
        pr = self.progress
        return {
            "progress": {
                k: getattr(pr, k)
                for k in (
                    "episode",
                    "steps",
                    "sim_seconds",
                    "wall_seconds",
                    "next_eval",
                    "last_eval",
                    "steps_to_optimal",
                    "sim_seconds_to_optimal",
                    "evaluations",
                )
            },
            "stopped_at_optimal": self.stopped_at_optimal,
            "rng": self.rng.bit_generator.state,
            "learners": {
                name: node.learner.state_dict() for name, node in self.h.nodes.items() if node.learner is not None
            },
        }

    def load_state_dict(self, state: dict) -> None:
        for k, v in state["progress"].items():
            setattr(self.progress, k, v)
        self.stopped_at_optimal = state.get("stopped_at_optimal", False)
        self.rng.bit_generator.state = state["rng"]
        for name, ls in state["learners"].items():
            learner = self.h.nodes[name].learner
            if learner is None:
                raise RunError(f"the checkpoint has task '{name}', which this hierarchy does not learn")
            learner.load_state_dict(ls)

    def summary(self) -> dict:
        pr = self.progress
        out: dict[str, Any] = {
            "episodes": pr.episode,
            "primitive_steps": pr.steps,
            "sim_seconds": round(pr.sim_seconds, 3),
            "sim_hours": round(pr.sim_seconds / 3600.0, 4),
            "wall_seconds": round(pr.wall_seconds, 3),
            "final_eval_return": pr.last_eval,
            "optimal_return": self.optimal,
            "steps_to_optimal": pr.steps_to_optimal,
            "sim_seconds_to_optimal": pr.sim_seconds_to_optimal,
            "evaluations": pr.evaluations,
            "policy_values": {n.name: n.learner.stored_values() for n in self.h.nodes.values() if n.learner},
            "policy_bytes": sum(n.learner.policy_bytes() for n in self.h.nodes.values() if n.learner),
        }
        if pr.steps:
            out["wall_us_per_step"] = round(1e6 * pr.wall_seconds / pr.steps, 3)
        if self.searcher is not None:
            out["search"] = self.searcher.summary()
            final = self.final
            if final is not None:
                out["final_evaluation"] = final
                if "report" in final and "goal_met" in final["report"]:
                    out["goal_met"] = final["report"]["goal_met"]
        if out["optimal_return"] is not None and not math.isfinite(out["optimal_return"]):
            out["optimal_return"] = None
        if self.continuing:
            # final_eval_return is then the greedy reward per second (see evaluate()).
            out["optimal_gain"] = self.optimal_gain
        last = self.last_evaluation
        if last is not None and not self.continuing and last.get("optimal_return") is not None:
            # The optimum over the final evaluation's own start states (sampled ones differ from all starts).
            out["optimal_return_of_eval"] = last["optimal_return"]
        out["notes"] = list(self.notes)
        out["warnings"] = self.warnings()
        last = self.last_evaluation
        if last is not None and last.get("exact"):
            out["final_eval_exact"] = True  # the final return is an expectation on the model, not a rollout mean
        elif last is not None and last.get("ci95") is not None and not self.continuing:
            out["final_eval_ci95"] = last["ci95"]  # a rollout mean of a stochastic world: ± this, 95 %
            out["evaluation_episodes"] = last["episodes"]
        return out
