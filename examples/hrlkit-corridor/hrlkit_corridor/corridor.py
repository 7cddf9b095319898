"""The key-and-door corridor: a small world with a two-level structure, like the taxi's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import hrlkit


@dataclass(frozen=True)
class CorridorSettings:
    """The corridor's settings, declared once: hrlkit validates YAML and documents them from here."""

    length: int = hrlkit.setting(8, "cells in the corridor", low=3, high=1000)
    max_steps: int = hrlkit.setting(200, "steps after which an episode is cut", low=1)


class Corridor(hrlkit.Simulator):
    """Fetch the key, then walk to the door at the end of the corridor.

    Description:
        ``length`` cells in a row. The key lies in one of the first
        ``length - 1`` cells; the door is the last cell and opens only for an
        agent carrying the key.

    State:
        ``pos`` (0 … length-1), ``has_key`` (bool), ``key_at`` (0 … length-2).

    Actions:
        ``Left``, ``Right`` (a wall at each end), ``Grab``, ``Open``.

    Rewards:
        −1 per move and per good Grab; +20 for opening the door with the key;
        −5 for a Grab away from the key or an Open anywhere else.

    Termination:
        The door is opened, or ``max_steps`` steps have passed (truncated).
    """

    def __init__(self, **settings: Any) -> None:
        s = CorridorSettings(**settings)
        length = self.length = s.length
        self.max_steps = s.max_steps
        self.deterministic = True  # reset(start) and step() draw nothing at random
        self.variables = (
            hrlkit.Variable("pos", "int", 0, length - 1, "the agent's cell"),
            hrlkit.Variable("has_key", "bool", doc="the agent carries the key"),
            hrlkit.Variable("key_at", "int", 0, length - 2, "where the key lies (until grabbed)"),
        )
        self.actions = tuple(hrlkit.Action(n) for n in ("Left", "Right", "Grab", "Open"))
        self.state = (0, False, 0)

    def reset(self, rng, start=None):
        if start is None:  # every random draw comes from rng: runs are reproducible and resumable
            start = (int(rng.integers(self.length)), False, int(rng.integers(self.length - 1)))
        self.state = tuple(start)
        return self.state

    def step(self, action, args=None):
        pos, has_key, key_at = self.state
        name = self.actions[action].name
        if name == "Grab":
            if has_key or pos != key_at:
                return self.state, -5.0, False, 1.0
            self.state = (pos, True, key_at)
            return self.state, -1.0, False, 1.0
        if name == "Open":
            if has_key and pos == self.length - 1:
                return self.state, 20.0, True, 1.0
            return self.state, -5.0, False, 1.0
        pos = max(0, pos - 1) if name == "Left" else min(self.length - 1, pos + 1)
        self.state = (pos, has_key, key_at)
        return self.state, -1.0, False, 1.0

    # -- optional: exact evaluation over every start, and the optimum to compare with --------
    def start_states(self):
        return [(p, False, k) for p in range(self.length) for k in range(self.length - 1)]

    def optimal_return_from(self, state, gamma: float = 1.0):
        """Walk to the key, grab it, walk to the door, open it (undiscounted)."""
        pos, _, key = state
        return -(abs(pos - key) + 1 + (self.length - 1 - key)) + 20.0

    def optimal_return(self, gamma: float = 1.0):
        starts = self.start_states()
        return sum(self.optimal_return_from(s) for s in starts) / len(starts)

    def picture(self, pos: int, key: int | None) -> str:
        """The corridor as one line of text: A the agent, K the key, D the door."""
        cells = ["."] * self.length
        cells[-1] = "D"
        if key is not None:
            cells[key] = "K"
        cells[pos] = "A"
        return "|" + " ".join(cells) + "|"
