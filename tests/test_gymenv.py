"""Gymnasium both ways (issue 15, item 3a): hrlkit's simulators as gymnasium.Env, passing check_env."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hrlkit
from hrlkit.loader import load_hierarchy


def _checked(env) -> None:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is.*infinity")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize(
    "source, overrides",
    [
        ("taxi5x5", {}),
        ("taxi5x5", {"simulator__params__rainy": True, "simulator__params__fickle": True}),
        ("taxi_gym", {}),  # a Gymnasium env through hrlkit and back
        ("frozenlake8x8", {}),
        ("follow_race", {}),  # the parking lot: continuous steer and throttle
        ("vancouver", {}),  # the driving taxi: Drive(steer, throttle), Pickup, Dropoff
        ("vancouver_hop", {}),  # the hop taxi: Hop(WP) for each node WP, Pickup, Dropoff, Park
    ],
)
def test_every_built_in_simulator_with_bounded_actions_passes_check_env(source, overrides):
    _checked(hrlkit.make_env(source, **overrides))


def test_the_spaces_come_from_the_declarations():
    taxi = hrlkit.make_env("taxi_gym")
    assert taxi.observation_space == gymnasium.spaces.MultiDiscrete([5, 5, 5, 4])  # decoded, each value's range
    assert taxi.action_space == gymnasium.spaces.Discrete(6)
    drive = hrlkit.make_env("vancouver")
    assert drive.action_space["args"].low.tolist() == [-1.0, -1.0] and drive.action_space["action"].n == 3
    hop = hrlkit.make_env("vancouver_hop")
    n = hop.sim.n_nodes
    assert hop.action_space == gymnasium.spaces.Discrete(n + 3)
    assert hop.choices[:2] == [(0, (1.0,)), (0, (2.0,))] and hop.choices[n:] == [(1, None), (2, None), (3, None)]


def test_a_hop_the_hierarchy_never_offers_is_an_invalid_move_in_the_env_and_an_error_outside():
    env = hrlkit.make_env("vancouver_hop")
    obs, _ = env.reset(seed=0)
    taxi = int(obs[0])
    far = next(w for w in range(1, env.sim.n_nodes + 1) if w != taxi and w not in env.sim.adjacent(taxi))
    near = env.sim.adjacent(taxi)[0]
    after, reward, terminated, _, _ = env.step(far - 1)
    assert tuple(after) == tuple(obs) and reward == env.sim.invalid_reward and not terminated
    after, reward, _, _, _ = env.step(near - 1)
    assert int(after[0]) == near and reward < 0 and reward != env.sim.invalid_reward
    sim = load_hierarchy(hrlkit.SHIPPED / "vancouver_hop.yaml").simulator
    sim.reset(np.random.default_rng(0), tuple(int(v) for v in obs))
    with pytest.raises(ValueError, match="not adjacent"):
        sim.step(0, (float(far),))


def test_an_episode_through_the_env_is_the_simulators(tmp_path):
    """The same seed gives the same episode as the simulator itself, step for step, with its yardstick intact."""
    env = hrlkit.make_env("taxi5x5")
    obs, _ = env.reset(seed=4)
    sim = hrlkit.make_env("taxi5x5").sim
    state = sim.reset(np.random.default_rng(4))
    assert tuple(obs) == state
    total, rng = 0.0, np.random.default_rng(0)
    for _ in range(300):
        a = int(rng.integers(6))
        obs, r, terminated, truncated, info = env.step(a)
        state, r2, done, _ = sim.step(a)
        assert (tuple(obs), r, terminated) == (state, r2, done) and info["sim_seconds"] == 1.0
        total += r
        if terminated or truncated:
            break
    assert truncated or terminated


def test_registered_ids_and_a_run_folder(tmp_path):
    env = gymnasium.make("hrlkit.gymenv:hrlkit/taxi-v0", rainy=True)
    _checked(env.unwrapped)
    assert env.unwrapped.sim.deterministic is False
    with pytest.raises(hrlkit.ConfigError, match="did you mean 'rainy'"):
        gymnasium.make("hrlkit.gymenv:hrlkit/taxi-v0", rainyy=True)
    hrlkit.train("taxi5x5", simulator__params__fickle=True, training__steps=500, results_dir=tmp_path, run_id="f")
    assert hrlkit.make_env(tmp_path / "f").sim.settings.fickle is True  # the run's own configuration
