"""A tiny third-party plugin: a one-step guessing game and a learner that always picks the first child."""

import hrlkit
from hrlkit.learner import Learner


class Guess(hrlkit.Simulator):
    """Say which side of a biased coin is up: the right guess pays 1, the wrong one nothing."""

    def __init__(self, side=1):
        self.side = side
        self.variables = (hrlkit.Variable("done", "bool"),)
        self.actions = (hrlkit.Action("Heads"), hrlkit.Action("Tails"))
        self.deterministic = True

    def reset(self, rng, start=None):
        return (False,)

    def step(self, action, args=None):
        return (True,), float(action == self.side), True, 1.0

    def start_states(self):
        return [(False,)]

    def optimal_return(self, gamma=1.0):
        return 1.0


class FirstChild(Learner):
    """Always picks the first executable child."""

    def choose(self, s, p, actions, rng, greedy):
        return 0


@hrlkit.hookimpl
def register_simulators():
    return [
        hrlkit.Component(
            "simulator",
            "coinflip",
            Guess,
            [hrlkit.Param("side", "int", 1, "the winning side")],
            doc="guess the side of a coin",
        )
    ]


@hrlkit.hookimpl
def register_learners():
    return [hrlkit.Component("learner", "first_child", FirstChild, doc="always the first child")]
