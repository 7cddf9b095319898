"""The hooks of hrlkit-corridor: what it adds to hrlkit, all in one place (the entry point names this module)."""

from __future__ import annotations

import argparse

import hrlkit

from .corridor import Corridor, CorridorSettings
from .sarsa import Sarsa, SarsaSettings
from .slide import PD, PDSettings, Push, PushSettings, Slide, SlideSettings
from .terminations import AtCellSettings, at_cell


@hrlkit.hookimpl
def register_simulators():
    return [
        hrlkit.Component(
            "simulator",
            "corridor",
            Corridor,
            settings=CorridorSettings,
            doc="a corridor with a key to fetch before the door at its end opens",
        ),
        hrlkit.Component(
            "simulator",
            "slide",
            Slide,
            settings=SlideSettings,
            doc="push a puck to stop on a mark (continuous control, runs batches)",
        ),
    ]


@hrlkit.hookimpl
def register_learners():
    return [
        hrlkit.Component(
            "learner",
            "sarsa",
            Sarsa,
            settings=SarsaSettings,
            doc="tabular SARSA(0) with a decaying epsilon (example plugin)",
        )
    ]


@hrlkit.hookimpl
def register_terminations():
    return [
        hrlkit.Component(
            "termination",
            "at_cell",
            at_cell,
            settings=AtCellSettings,
            doc="the position equals a target (example plugin)",
        )
    ]


@hrlkit.hookimpl
def register_policies():
    # extra: what a policy-search learner needs to know (how many weights, their box, batches allowed).
    return [
        hrlkit.Component(
            "policy",
            "pd",
            PD,
            settings=PDSettings,
            doc="force = tanh(a e - b v) (example plugin)",
            extra={"n_weights": 2, "bounds": (-1.0, 1.0), "batched": True},
        )
    ]


@hrlkit.hookimpl
def register_tasks():
    return [
        hrlkit.Component(
            "task", "push", Push, settings=PushSettings, doc="push the puck with a registered policy (example plugin)"
        )
    ]


def corridor_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--length", type=int, default=8, help="cells in the corridor (default 8)")
    parser.add_argument("--key", type=int, default=None, help="where the key lies (default: every cell)")


def corridor_command(args: argparse.Namespace) -> int:
    """``hrlkit corridor``: draw the corridor and print the optimal return from the first cell."""
    try:
        world = Corridor(length=args.length)
    except TypeError as exc:
        raise hrlkit.ConfigError(f"--length: {exc}") from None
    if args.length < 3:
        raise hrlkit.ConfigError(f"--length must be at least 3, got {args.length}")
    keys = range(args.length - 1) if args.key is None else [args.key]
    for key in keys:
        if not 0 <= key < args.length - 1:
            raise hrlkit.ConfigError(f"--key must be 0..{args.length - 2}, got {key}")
        print(f"{world.picture(0, key)}  optimal return {world.optimal_return_from((0, False, key)):g}")
    print(f"over all {len(world.start_states())} starts: {world.optimal_return():g}")
    return 0


@hrlkit.hookimpl
def register_commands():
    return [
        hrlkit.Command(
            "corridor", "draw the example corridor and its optimal returns", corridor_arguments, corridor_command
        )
    ]
