"""Stochastic driving: actuation and dynamics noise, seeded; MB-MAXQ's model stays as large as what it reads."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DATA
from hrlkit.errors import ConfigError
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.city.drive import DRIVE, CityDrive, X, Y
from hrlkit.plugins.learners.mb_maxq import MBMaxQ
from hrlkit.training import Trainer

LADDER = DATA / "maps" / "ladder.yaml"
NOISE = {"steer_noise": 0.05, "throttle_noise": 0.05, "grip_noise": 0.1, "mass_noise": 0.1}


def _drive(sim: CityDrive, seed: int, steps: int = 30) -> list[tuple]:
    sim.reset(np.random.default_rng(seed), start=(1, 2, 3))
    return [sim.step(DRIVE, (0.0, 0.8))[0] for _ in range(steps)]


def test_noise_is_seeded_and_changes_the_drive():
    noisy, calm = CityDrive(LADDER, **NOISE), CityDrive(LADDER)
    assert not noisy.deterministic and calm.deterministic
    a, b, c = _drive(noisy, 0), _drive(noisy, 0), _drive(noisy, 1)
    assert a == b  # the same seed: the same noise, state for state
    assert a != c
    quiet = _drive(calm, 0)
    assert quiet == _drive(calm, 5)  # without noise the seed does not matter
    assert max(abs(s[Y] - q[Y]) for s, q in zip(a, quiet)) > 0.01  # steering noise moves the car off the line
    assert abs(a[-1][X] - quiet[-1][X]) > 0.1


def test_dynamics_are_drawn_per_episode():
    sim = CityDrive(LADDER, grip_noise=0.2, mass_noise=0.2)
    rng = np.random.default_rng(3)
    cars = []
    for _ in range(3):
        sim.reset(rng, start=(1, 2, 3))
        cars.append((sim._live.mu, sim._live.m))
    assert len(set(cars)) == 3
    base = CityDrive(LADDER)._live
    assert all(0.5 * base.mu <= mu <= 1.5 * base.mu and 0.5 * base.m <= m <= 1.5 * base.m for mu, m in cars)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"driving": "atlas", "steer_noise": 0.1}, "steer_noise needs driving: live"),
        ({"vehicle": "pybullet", "grip_noise": 0.1}, "grip_noise needs the numpy car"),
    ],
)
def test_noise_where_it_cannot_apply_is_one_line(settings, message):
    with pytest.raises(ConfigError, match=message):
        CityDrive(LADDER, **settings)


def _noisy_taxi(episodes: int):
    overrides = [f"simulator.params.map_file={LADDER}", "simulator.params.driving=live"]
    overrides += [f"simulator.params.{k}={v}" for k, v in NOISE.items()]
    overrides += ["defaults.learner=mb_maxq", f"training.episodes={episodes}", "training.eval_every_steps=0"]
    h = load_hierarchy("vancouver", overrides=overrides + ["training.eval_episodes=2"])
    Trainer(h).train()
    return h


def _outcomes(h) -> int:
    return sum(len(v) for name in ("Get", "Put") for v in h.nodes[name].learner.out.values())


def test_mb_maxq_model_stays_bounded_under_noise(monkeypatch):
    """Every noisy drive ends in a state never seen before; the model records what Get and Put read of it
    (the node, the passenger, stopped or not), so it stops growing while the samples go on."""
    short, long = _noisy_taxi(15), _noisy_taxi(45)
    assert sum(long.nodes["Get"].learner.n.values()) > 2000  # samples
    assert _outcomes(long) <= _outcomes(short) + 10  # three times the driving, (almost) no new outcomes
    reads = long.nodes["Get"].learner._reads
    assert all(long.variable_names[i] not in ("X", "Y", "Yaw", "Vx", "Vy") for i in reads)
    monkeypatch.setattr(MBMaxQ, "_recorded_as", lambda self, s2, ended: s2)  # raw states as keys: the path before
    raw = _noisy_taxi(15)
    assert _outcomes(raw) > 2 * _outcomes(short)  # a new outcome for (almost) every noisy end state


def test_the_vancouver_experiment_measures_a_noisy_world_against_the_noise_free_optimum():
    from hrlkit.plugins.experiments.vancouver import FILE, optimum_of_eval_starts

    world = [f"simulator.params.map_file={LADDER}", "simulator.params.driving=live"]
    live, _, of_live = optimum_of_eval_starts(FILE, world)
    noisy, _, of_noisy = optimum_of_eval_starts(FILE, world + ["simulator.params.steer_noise=0.1"])
    atlas, _, of_atlas = optimum_of_eval_starts(FILE, [world[0], "simulator.params.driving=atlas"])
    assert live == noisy == atlas > 0  # the same starts, the same car: the atlas's optimum
    assert of_live == of_atlas == "the simulator" and of_noisy == "the same simulator without noise"
