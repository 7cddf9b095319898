"""The training settings of a hierarchy file (its ``training:`` section), declared once.

The loader checks the section against :data:`TRAINING_PARAMS`, the reference
page lists them, and the trainer reads the resolved values: all from
:class:`TrainingSettings`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .components import params_of, setting

#: A budget beyond this (10^12 episodes or steps: decades of computing) is a typo, not a plan.
BUDGET_LIMIT = 10**12


@dataclass(frozen=True)
class TrainingSettings:
    """What a run trains for, how it is evaluated and how often it is checkpointed."""

    episodes: int | None = setting(None, "stop after this many training episodes", low=1, high=BUDGET_LIMIT)
    steps: int | None = setting(
        None, "stop after this many primitive steps (the first budget reached wins)", low=1, high=BUDGET_LIMIT
    )
    seed: int = setting(0, "seed of everything random in the run", low=0)
    eval_every_steps: int = setting(
        1000, "evaluate the greedy policy every this many primitive steps (0: at the end)", low=0
    )
    eval_episodes: int = setting(
        0,
        "episodes per evaluation; 0: every start state the simulator lists, else 100 "
        "(a continuing simulator: 10 rollouts)",
        low=0,
    )
    eval_repeats: int = setting(1, "runs per listed start state (for stochastic simulators)", low=1)
    eval_max_steps: int | None = setting(None, "step limit of an evaluation episode (default: the simulator's)", low=1)
    eval_exact: bool = setting(
        True,
        "evaluate the greedy policy exactly on the simulator's transition model where it offers one "
        "(an expectation over its start states, no rollouts)",
    )
    eval_seed: int = setting(12345, "seed of the evaluation episodes (the same for every evaluation)", low=0)
    stop_at_optimal: bool = setting(False, "stop as soon as an evaluation reaches the optimal return")
    stop_after_holding: int = setting(
        1,
        "with stop_at_optimal: stop after this many evaluations in a row at the optimum (1: the first; more "
        "lets a curve show that it holds there)",
        low=1,
    )
    optimal_tolerance: float = setting(1e-6, "how close to the optimum an evaluation must be to count", low=0.0)
    warn_shortfall: float = setting(
        0.1,
        "the run warns (last lines, summary.json) when its final greedy evaluation is below the known optimum by "
        "more than this fraction of |optimum|",
        low=0.0,
    )
    eval_horizon: int = setting(
        2000,
        "continuing simulators: primitive steps of each greedy rollout; the "
        "evaluation is the reward per second over all of them",
        low=1,
    )
    gain_tolerance: float = setting(
        0.05, "continuing simulators: an evaluation within this fraction of the optimal gain counts as optimal", low=0.0
    )
    checkpoint_every_episodes: int = setting(500, "write a checkpoint every this many episodes", low=1)
    max_steps_per_episode: int | None = setting(
        None, "step limit of a training episode (default: the simulator's)", low=1
    )


TRAINING_PARAMS = params_of(TrainingSettings)
