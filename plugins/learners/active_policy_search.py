"""Active policy search (thesis §3.2.1, Algorithm 2) as a learner of a parameterised task.

The learner trains the weights of the policy of one hard-coded task of the
``controller`` kind (``behaviour: {name: controller, params: {policy: ...}}``),
for any registered policy with N weights. It is a black-box learner: one trial
installs candidate weights in the task's policy and evaluates them the way a
greedy evaluation of the hierarchy does (every start state the simulator
lists, e.g. the 10 headings of the parking lot, or ``eval_episodes`` sampled
starts); the trial's value is the mean return. ``hrlkit.bayesopt`` proposes
the candidates:

    1: at iteration N, update the GP posterior and EI over D_{1:N}   (Algorithm 2)
    2: x_{N+1} = argmax EI(x)  (DIRECT over the unit box, rescaled to [low, high]^N)
    3: V_{N+1} = mean return of x_{N+1}; halt on max_evals, time_budget or target
    4: D_{1:N+1} = D_{1:N} + (x_{N+1}, V_{N+1})

Fast path: when the task is the root, its policy declares ``batched`` (it
takes a (B, N) array of weights and feature columns) and the simulator has
``run_batch`` (many episodes in lockstep), a whole batch of candidates (the
Latin hypercube) is evaluated in one vectorised run; it gives the same values
as the executor (tests/test_active_policy_search.py checks this). Otherwise
the trainer's ``evaluate_policy`` runs the episodes through the executor.

After training the best weights are in the task's policy (and in
``policy.pkl``), in the run folder as ``weights.json``, and, with
``save_weights: PATH`` in the YAML, at that path, where another hierarchy's
controller can load them (``weights: PATH``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

import hrlkit
from hrlkit.bayesopt import ActivePolicySearch, BOSettings
from hrlkit.behaviour import PolicyBehaviour
from hrlkit.executor import lockstep_callbacks
from hrlkit.learner import BlackBoxLearner
from hrlkit.runs import atomic_write_text

S = hrlkit.setting
_D = BOSettings()  # the optimiser's defaults are the YAML defaults: one place for both


def default_n_init(n_weights: int) -> int:
    """The initial design of a policy search: 4/3 of the number of weights (20 for the 15 Follow weights).

    Measured on the Follow task (docs/bayesopt.md): with the thesis's 45 points
    only 15 guided evaluations come before the 60th, and the goal was met at 60
    evaluations in 5 of 8 runs (seeds 0-3, both cars); with 20 points (and
    rank-transformed values) in 8 of 8 there, and in 20 of 24 over seeds 0-11
    (the old defaults: 16 of 24; the gain is on the race car, the buggy is level).
    The optimiser's own default (``BOSettings.n_init``, 3 x dim) is kept for
    test functions, where it was measured.
    """
    return max(2, round(4 * n_weights / 3))


#: The policy-search defaults that differ from BOSettings' (see default_n_init).
POLICY_SEARCH_TRANSFORM = "rank"


@dataclass(frozen=True)
class SearchSettings:
    """BOSettings fields as YAML settings (the pairs `width` and `eps` as *_start / *_end), with its defaults.

    Two defaults are the policy search's own: n_init (see default_n_init) and transform.
    """

    max_evals: int = S(_D.max_evals, "stop after this many policy evaluations (the thesis: 45 + ~40)", low=1)
    n_init: int | None = S(
        None, "Latin-hypercube points before the GP steers (default: 4/3 x weights, 20 for 15)", low=1
    )
    time_budget: float | None = S(_D.time_budget, "stop after this many seconds of wall time", low=0.0)
    target: float | None = S(_D.target, "stop once the best value reaches this")
    kernel: str = S(
        _D.kernel, "GP kernel: se (the thesis's Gaussian), matern32 or matern52", choices=("se", "matern32", "matern52")
    )
    mean: str = S(
        _D.mean,
        "GP prior mean: zero, constant, learned (GLS on basis) or auto (learned where it predicts "
        "left-out points better than constant, chosen each step)",
        choices=("zero", "constant", "learned", "auto"),
    )
    basis: str = S(_D.basis, "regressors of a learned mean", choices=("constant", "linear", "quadratic"))
    hyperparameters: str = S(
        _D.hyperparameters,
        "anneal: the thesis's annealed width; map: fit length-scales each step",
        choices=("anneal", "map"),
    )
    ard: bool = S(_D.ard, "map: one length-scale per weight (else one for all)")
    width_start: float = S(_D.width[0], "anneal: kernel width at the first guided step, in units of sqrt(N)", low=1e-3)
    width_end: float = S(_D.width[1], "anneal: kernel width at the last guided step, in units of sqrt(N)", low=1e-3)
    width_schedule: str = S(_D.width_schedule, "how the width moves", choices=("constant", "linear", "geometric"))
    eps_start: float = S(_D.eps[0], "exploration multiplier eps of EI at the first guided step", low=0.0)
    eps_end: float = S(_D.eps[1], "eps at the last guided step", low=0.0)
    eps_schedule: str = S(_D.eps_schedule, "how eps moves", choices=("constant", "linear", "geometric"))
    horizon: int | None = S(_D.horizon, "guided steps the schedules span (default: max_evals - n_init)", low=1)
    acquisition: str = S(_D.acquisition, "logei, ei or ucb", choices=("logei", "ei", "ucb"))
    ei_form: str = S(_D.ei_form, "jones: eps sigma phi(z); thesis: eq. 3.11 with sigma^2", choices=("jones", "thesis"))
    noise: float = S(_D.noise, "GP nugget relative to the signal variance", low=0.0)
    direct_maxfun: int = S(_D.direct_maxfun, "DIRECT's evaluations per proposal", low=10)
    polish: int = S(_D.polish, "L-BFGS-B restarts that polish DIRECT's best points", low=0)
    dup_tol: float = S(_D.dup_tol, "a proposal this close to an evaluated point is rejected", low=0.0)
    transform: str = S(
        POLICY_SEARCH_TRANSFORM,
        "values the GP sees: rank (Gaussian copula), log or none",
        choices=("none", "rank", "log"),
    )


@dataclass(frozen=True)
class ActivePolicySearchSettings(SearchSettings):
    """Settings of ``active_policy_search``: the search's, then those of the policy's weights."""

    n_weights: int | None = S(None, "number of policy weights (default: what the policy declares)", low=1)
    low: float | None = S(None, "lower bound of every weight (default: the policy's, else -1)")
    high: float | None = S(None, "upper bound of every weight (default: the policy's, else 1)")
    save_weights: str | None = S(
        None, "also write the best weights here (JSON), e.g. weights/follow_race.json", type="output"
    )
    warm_start: list | None = S(
        None,
        "weights to evaluate before the design: weight files (JSON with 'weights', "
        "relative to the YAML file) or lists of numbers, e.g. weights trained on the other "
        "simulator",
    )
    fast: bool = S(True, "evaluate batches of candidates in one vectorised run when the simulator can")


def bo_settings(s: SearchSettings) -> BOSettings:
    """The optimiser settings from the learner's."""
    kw = {f.name: getattr(s, f.name) for f in fields(SearchSettings) if not f.name.startswith(("width_", "eps_"))}
    kw["width"] = (s.width_start, s.width_end)
    kw["eps"] = (s.eps_start, s.eps_end)
    kw["width_schedule"], kw["eps_schedule"] = s.width_schedule, s.eps_schedule
    return BOSettings(**kw)


def search_space(node, **params: Any) -> tuple[int, tuple[float, float]]:
    """(number of weights, (low, high)) of the task's policy; ValueError when the task cannot be trained.

    The learner component's ``check``: ``hrlkit validate`` runs it without building the learner.
    """
    behaviour = node.behaviour
    if node.kind != "behaviour" or not isinstance(behaviour, PolicyBehaviour):
        raise ValueError(
            "active_policy_search trains the policy of a hard-coded task driven by a policy "
            "(behaviour: {name: controller, params: {policy: ...}}); "
            f"'{node.name}' is a {node.kind} task"
            + ("" if node.kind != "behaviour" else " whose behaviour has no policy")
        )
    extra = behaviour.policy_component.extra
    n = params.get("n_weights") or extra.get("n_weights")
    if n is None and isinstance(behaviour.weights, list):
        n = len(behaviour.weights)
    if not n:
        raise ValueError(
            f"policy '{behaviour.policy_component.name}' does not say how many weights it has; give n_weights"
        )
    lo, hi = extra.get("bounds", (-1.0, 1.0))
    lo = lo if params.get("low") is None else params["low"]
    hi = hi if params.get("high") is None else params["high"]
    if not lo < hi:
        raise ValueError(f"low ({lo}) must be below high ({hi})")
    return int(n), (float(lo), float(hi))


class ActivePolicySearchLearner(BlackBoxLearner):
    """Black-box learner of a controller task's policy weights (see the module docstring)."""

    Settings = ActivePolicySearchSettings

    def __init__(self, node, **params: Any):
        super().__init__(node, **params)
        s = self.settings = ActivePolicySearchSettings(**params)
        self.n_weights, self.bounds = search_space(node, **params)
        self.behaviour: PolicyBehaviour = node.behaviour
        self.policy_component = self.behaviour.policy_component
        bo = bo_settings(s)
        if bo.n_init is None:
            bo.n_init = min(default_n_init(self.n_weights), bo.max_evals or 10**9)
        self._bo, self._seed = bo, int(node.hierarchy.training.get("seed") or 0)
        self._opt: ActivePolicySearch | None = None  # built on first use (its design takes ~1 s)
        self.weights: np.ndarray | None = None
        self.warm = [self._read_weights(w) for w in (s.warm_start or [])]

    @property
    def opt(self) -> ActivePolicySearch:
        if self._opt is None:
            self._opt = ActivePolicySearch([self.bounds] * self.n_weights, settings=self._bo, seed=self._seed)
        return self._opt

    # -- the black-box interface used by the trainer ------------------------------
    def total_trials(self) -> int:
        return self._bo.max_evals or 0

    def search_done(self) -> bool:
        return self.opt.done()

    @property
    def best_value(self) -> float:
        return self.opt.best_value

    def run_trials(self, evaluate_policy) -> list[dict]:
        """Evaluate the next batch of candidates (Algorithm 2, lines 3-5); one dict per trial."""
        batch = self._batch_evaluator()
        if self.warm:  # warm-start points first, all at once
            X, self.warm = np.array(self.warm), []
        else:
            X = self.opt.ask_batch() if batch is not None else self.opt.ask()[None, :]
        if batch is not None:
            results = batch(X)
        else:
            results = []
            for w in X:
                self.install(w)
                res = evaluate_policy()
                results.append(
                    {
                        "value": res["mean_return"],
                        "episodes": res["episodes"],
                        "steps": res["steps"],
                        "sim_seconds": res["sim_seconds"],
                    }
                )
        trials = []
        for w, res in zip(X, results):
            self.opt.tell(w, res["value"])
            trials.append({**res, "best": self.opt.best_value})
        self.install(self.opt.best_x)
        return trials

    def finish(self) -> None:
        if self.opt.n_evals:
            self.install(self.opt.best_x)

    def summary(self) -> dict:
        opt = self.opt
        if not opt.n_evals:
            return {"evaluations": 0}
        return {
            "task": self.node.name,
            "policy": self.policy_component.name,
            "evaluations": opt.n_evals,
            "best_value": opt.best_value,
            "best_evaluation": int(np.argmax(opt.values)) + 1,
            "best_weights": [float(x) for x in opt.best_x],
            "search_seconds": round(opt.elapsed, 3),
            "settings": {k: v for k, v in opt.state_dict()["settings"].items()},
        }

    # -- weights ----------------------------------------------------------------------
    def _read_weights(self, item) -> list[float]:
        if isinstance(item, str):
            path = Path(item)
            if not path.is_absolute():
                path = self.node.hierarchy.path.parent / path
            try:
                data = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise ValueError(f"warm_start: cannot read weights from {path}: {exc}") from None
            item = data.get("weights") if isinstance(data, dict) else data
        w = np.asarray(item, dtype=float).ravel() if isinstance(item, list) else None
        if w is None or w.size != self.n_weights or not np.all(np.isfinite(w)):
            raise ValueError(f"warm_start: each entry must give {self.n_weights} finite weights")
        return np.clip(w, *self.bounds).tolist()

    def install(self, w) -> None:
        """Put weights ``w`` into the task's policy."""
        self.weights = np.asarray(w, dtype=float)
        self.behaviour.set_weights([float(x) for x in self.weights])

    def save_outputs(self, run_dir: Path) -> list[Path]:
        """weights.json in the run folder, and the YAML's save_weights path; returns the paths written."""
        if not self.opt.n_evals:
            return []
        paths = [Path(run_dir) / "weights.json"]
        if self.settings.save_weights:
            paths.append(Path(self.settings.save_weights))
        info = {
            "task": self.node.name,
            "evaluations": self.opt.n_evals,
            "hierarchy": self.node.hierarchy.name,
            "simulator": self.node.hierarchy.simulator.describe(),
        }
        save = self.policy_component.extra.get("save_weights")
        for path in paths:
            path.parent.mkdir(parents=True, exist_ok=True)
            if save is not None:
                save(
                    path, self.opt.best_x, value=self.opt.best_value, simulator=self.node.hierarchy.simulator, info=info
                )
            else:
                atomic_write_text(
                    path,
                    json.dumps(
                        {
                            "format": "hrlkit.policy-weights",
                            "version": 1,
                            "policy": self.policy_component.name,
                            "weights": [float(x) for x in self.opt.best_x],
                            "value": self.opt.best_value,
                            "info": info,
                        },
                        indent=2,
                    )
                    + "\n",
                )
        return paths

    # -- the vectorised path ------------------------------------------------------------
    def _batch_evaluator(self):
        """A function evaluating (P, N) candidates in one run, or None when only the executor can."""
        h, node = self.node.hierarchy, self.node
        sim, behaviour = h.simulator, self.behaviour
        settings = h.training
        limit = settings.get("eval_max_steps") or settings.get("max_steps_per_episode")
        starts = sim.start_states() if not settings.get("eval_episodes") else None
        if not (
            self.settings.fast
            and h.root is node
            and sim.supports_batch
            and starts
            and self.policy_component.extra.get("batched")
            and node.children[behaviour.slot].node.args is None
            and (limit is None or limit >= sim.max_steps)
        ):
            return None
        E = len(starts)
        limit = sim.max_batch  # episodes one run_batch call may hold
        per_run = max(1, limit // E) if limit else None  # candidates per call

        def evaluate(X: np.ndarray) -> list[dict]:
            if per_run is not None and len(X) > per_run:  # the simulator wants smaller batches
                return [t for lo in range(0, len(X), per_run) for t in evaluate(X[lo : lo + per_run])]
            P_ = len(X)
            # One weight vector per episode; the root task runs as the executor would run it.
            act, stop = lockstep_callbacks(h, behaviour.make_policy(np.repeat(X, E, axis=0)), P_ * E)
            out = sim.run_batch(starts * P_, act, stop)
            trials = []
            for i in range(P_):
                part = out[i * E : (i + 1) * E]
                trials.append(
                    {
                        "value": float(np.mean([r["return"] for r in part])),
                        "episodes": E,
                        "steps": sum(r["steps"] for r in part),
                        "sim_seconds": sum(r["sim_seconds"] for r in part),
                    }
                )
            return trials

        return evaluate

    # -- persistence --------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "optimizer": self.opt.state_dict(),
            "warm": [list(w) for w in self.warm],
            "weights": None if self.weights is None else [float(x) for x in self.weights],
        }

    def load_state_dict(self, state: dict) -> None:
        self._opt = ActivePolicySearch.from_state_dict(state["optimizer"])
        self.warm = [list(w) for w in state.get("warm", [])]
        if state.get("weights") is not None:
            self.install(state["weights"])

    def stored_values(self) -> int:
        return self.n_weights
