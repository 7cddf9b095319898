"""Undoing a training episode that the simulator broke (NaN, infinities, explosions).

The executor abandons an episode as soon as the simulator returns a number
it cannot learn from (:data:`hrlkit.executor.LIMIT`). By then the learners
have already updated for the steps before the fault, so the trainer puts
them back as they were before the episode, without paying for a copy of
every table before every episode:

* every few episodes :class:`Rollback` keeps a snapshot (the pickled
  learner states and the generator state), spaced so that taking it costs
  about :data:`OVERHEAD` of the training time;
* it records the return and length of each episode since that snapshot;
* after a fault it builds fresh learners, loads the snapshot into them (as
  ``--resume`` loads a checkpoint) and replays those episodes, which
  an episode's contract makes a function of the generator's state
  (:meth:`hrlkit.simulator.Simulator.reset`). The replay is checked against
  the recorded returns and lengths; if it differs (a
  simulator that is not a function of its seed) the learners are left as
  they were at the snapshot, and the error says so.

Replaying costs up to about ``1 / OVERHEAD`` snapshot times, once, on the
way to an error.
"""

from __future__ import annotations

import math
import pickle
import time
from typing import TYPE_CHECKING, Any

from .errors import SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from .executor import EpisodeResult
    from .training import Trainer

#: The share of training time that snapshots may take.
OVERHEAD = 0.005


class Rollback:
    """Snapshots of a trainer's learners, and the replay that restores them after a fault."""

    def __init__(self, trainer: Trainer):
        self.trainer = trainer
        self.snapshot: tuple[int, bytes, Any] | None = None  # (episodes done, learner states, rng state)
        self.since: list[tuple[float, int]] = []  # (return, steps) of each episode after it
        self.every = 1  # episodes between snapshots
        self.snapshot_seconds = 0.0
        self.episode_seconds = 0.0  # wall time of the episodes since the snapshot

    def _learner_states(self) -> bytes:
        nodes = self.trainer.h.nodes
        return pickle.dumps(
            {name: node.learner.state_dict() for name, node in nodes.items() if node.learner is not None},
            protocol=pickle.HIGHEST_PROTOCOL,
        )

    def _restore(self, blob: bytes, rng_state: dict) -> None:
        nodes = self.trainer.h.nodes
        for name, state in pickle.loads(blob).items():
            node = nodes[name]
            if node.learner_factory is not None:
                # A fresh learner, as --resume has: nothing the broken episode left half-done survives.
                node.learner = node.learner_factory(node, **node.learner_params)
            assert node.learner is not None
            node.learner.load_state_dict(state)
        self.trainer.rng.bit_generator.state = rng_state

    # -- around each training episode ----------------------------------------------
    def before_episode(self) -> None:
        if self.snapshot is None or len(self.since) >= self.every:
            self._take()

    def after_episode(self, result: EpisodeResult, seconds: float) -> None:
        self.since.append((result.ret, result.steps))
        self.episode_seconds += seconds

    def _take(self) -> None:
        if self.since and self.episode_seconds > 0:
            per_episode = self.episode_seconds / len(self.since)
            self.every = max(1, math.ceil(self.snapshot_seconds / (OVERHEAD * per_episode)))
        t0 = time.perf_counter()
        self.snapshot = (self.trainer.progress.episode, self._learner_states(), self.trainer.rng.bit_generator.state)
        self.snapshot_seconds = time.perf_counter() - t0
        self.since, self.episode_seconds = [], 0.0

    # -- after a fault ----------------------------------------------------------------
    def undo_episode(self, fault: SimulationError) -> SimulationError:
        """Put the learners back as before the broken episode; return the error to raise."""
        trainer = self.trainer
        episode = trainer.progress.episode + 1
        assert self.snapshot is not None  # taken before the first episode
        done_at, blob, rng_state = self.snapshot
        self._restore(blob, rng_state)
        exact = True
        try:
            for ret, steps in self.since:
                res = trainer.executor.run_episode(trainer.rng, learn=True)
                if (res.ret, res.steps) != (ret, steps):
                    exact = False
                    break
        except SimulationError:
            exact = False
        if exact:
            note = f"the learners are as they were before episode {episode}"
        else:
            self._restore(blob, rng_state)
            note = (
                f"replaying episodes {done_at + 1}-{episode - 1} gave different results (the simulator is not "
                f"a function of its seed), so the learners are as they were after episode {done_at}"
            )
        return SimulationError(f"training episode {episode}, {fault}; {note}")
