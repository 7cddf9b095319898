"""V_Nav (thesis Algorithm 3) on the hop-mode city taxi: it learns shortest routes, faster than tabular MAXQ."""

from __future__ import annotations

import statistics

import numpy as np
import pytest

from conftest import DATA, HIERARCHIES
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy

LADDER = [
    "simulator.params.map_file=" + str(DATA / "maps" / "ladder.yaml"),
    "training.stop_at_optimal=true",
    "training.eval_every_steps=20",
    "training.episodes=null",
    "training.eval_episodes=0",
    "training.steps=6000",
]
VNAV = [
    "tasks.Navigate.learner.name=vnav",
    "tasks.Navigate.learner.params.lengthscale=200",
    "tasks.Navigate.learner.params.lengthscale_end=100",
    "tasks.Navigate.learner.params.anneal_episodes=50",
]


def episodes_to_optimal(overrides, seed):
    res = train_run(HIERARCHIES / "vancouver_hop.yaml", LADDER + overrides, results_dir=None, seed=seed)
    s = res["summary"]
    assert s["final_eval_return"] == pytest.approx(s["optimal_return"], abs=1e-6), (overrides, seed)
    return next(
        r["episode"] for r in res["rows"] if r["eval_return"] != "" and r["eval_return"] >= s["optimal_return"] - 1e-6
    )


def test_vnav_finds_the_shortest_routes_in_fewer_episodes_than_tabular_navigate():
    seeds = range(4)
    tabular = [episodes_to_optimal(["tasks.Navigate.learner=maxq_q"], seed) for seed in seeds]  # ε-greedy MAXQ-Q
    active = [episodes_to_optimal(VNAV, seed) for seed in seeds]  # V_Nav GP, EI
    greedy = [
        episodes_to_optimal(VNAV + ["tasks.Navigate.learner.params.exploration=epsilon"], seed) for seed in seeds
    ]  # V_Nav, ε-greedy
    # Optimal on every start of the map (both phases, all stands) and sooner than the tabular learner.
    assert statistics.median(active) * 1.5 <= statistics.median(tabular), (active, tabular)
    assert statistics.median(greedy) * 1.5 <= statistics.median(tabular), (greedy, tabular)


def test_the_data_starts_with_zero_at_every_target_and_the_gp_transfers():
    # With the data's mean the GP carries an observation to its neighbours only (the default, a mean learned on
    # the distance to go, would also lower every pair far from its target).
    h = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml", ["tasks.Navigate.learner.params.mean=data"])
    nav = h.nodes["Navigate"].learner
    stands = h.simulator.stand_nodes
    nav.flush()
    assert sorted(nav.index) == sorted((t, t) for t in stands)  # 22 seeds, V = 0
    assert nav.gp.n == 22
    t = stands[0]
    c = next(n for n in range(1, 62) if n not in stands)
    # One observation far from the target lowers the estimate of its neighbours, less so further away.
    nav._write(c, t, -300.0)
    xy = nav.xy
    d = np.hypot(*(xy[1:] - xy[c]).T)
    near, far = int(np.argsort(d)[1]) + 1, int(np.argsort(d)[-1]) + 1
    assert nav.V(c, t) == -300.0
    assert nav.V(near, t) < nav.V(far, t) <= 0.5
    assert nav.capacity == 61 * 22


def _spread(out: dict) -> None:
    """The wide kernel carries the start's observed value further onto the unvisited node next to it."""
    small, large = out["table"]["small"], out["table"]["large"]
    key = {name: f"V at {name} {at}" for name, at in out["landmarks"].items()}
    start = small[key["start"]]
    assert start == large[key["start"]] < 0  # an observed value is kept as is
    near = key["nearest unvisited node"]
    assert abs(large[near] - start) < abs(small[near] - start)
    assert large["kernel_width_m"] == 3 * small["kernel_width_m"]


def test_vnav_map_experiment_a_larger_kernel_spreads_the_observations(tmp_path):
    from hrlkit.plugins.experiments import vnav_map

    out = vnav_map.run(tmp_path, quick=True)
    small, large = out["table"]["small"], out["table"]["large"]
    assert small["observations"] == large["observations"] == 7  # 6 on the route + V(T, T) = 0
    assert (small["kernel_width_m"], large["kernel_width_m"]) == (15.0, 45.0)  # 0.6 and 1.8 x the 25 m spacing
    assert out["landmarks"]["start"] == "(50, 100)"
    _spread(out)
    assert all((tmp_path / f"vnav_map_{k}.png").exists() for k in ("small", "large"))


def test_vnav_map_experiment_takes_a_map_and_scales_its_widths_to_it(tmp_path):
    from hrlkit.plugins.city import write_city
    from hrlkit.plugins.experiments import vnav_map

    city = write_city(
        tmp_path / "c.yaml", blocks=(4, 3), block_length=(200.0, 200.0), oneway_fraction=0.0, stands=4, seed=1
    )
    out = vnav_map.run(tmp_path / "out", quick=True, map=str(tmp_path / "c.yaml"))
    hops = city.shortest_paths(lambda _e: 1.0)
    farthest = max(hops.distance(a.node, b.node) for a in city.stands for b in city.stands if a is not b)
    assert out["table"]["small"]["observations"] == farthest + 1  # one per intersection driven + V(T, T)
    assert out["table"]["small"]["kernel_width_m"] == 0.6 * city.median_street_length() == 120.0
    _spread(out)


def test_the_gp_can_learn_its_mean_on_the_distance_still_to_go():
    from hrlkit.gp import GaussianProcess, basis

    X = np.array([[0.0, 0.0, 3.0, 4.0], [1.0, 1.0, 1.0, 1.0]])
    assert basis("pair_distance", X).tolist() == [[1.0, 5.0], [1.0, 0.0]]
    # Values falling by 2 per metre still to go, seen only within 100 m of the target.
    rng = np.random.default_rng(0)
    near = np.column_stack([rng.uniform(0, 100, (30, 2)), np.zeros((30, 2))])
    v = -2.0 * np.hypot(near[:, 0], near[:, 1])
    far = np.array([[800.0, 600.0, 0.0, 0.0]])  # 1 km away, 10 widths from any data
    learned = GaussianProcess(lengthscale=50.0, mean="learned", basis="pair_distance").fit(near, v)
    constant = GaussianProcess(lengthscale=50.0, mean="constant").fit(near, v)
    assert learned.predict(far, return_var=False)[0] == pytest.approx(-2000.0, rel=1e-3)
    assert constant.predict(far, return_var=False)[0] == pytest.approx(np.mean(v), rel=1e-3)  # the data's mean


def test_vnav_options_shape_the_kernel_and_reopen_stored_values(monkeypatch):
    h = load_hierarchy(
        HIERARCHIES / "vancouver_hop.yaml",
        [
            "tasks.Navigate.learner.params.target_width_ratio=2.0",
            "tasks.Navigate.learner.params.mean=distance",
        ],
    )
    nav = h.nodes["Navigate"].learner
    ls = nav.ls0
    assert nav.gp.lengthscale.tolist() == [ls, ls, 2 * ls, 2 * ls] and nav.gp.mean == "learned"
    for _ in range(nav.anneal):
        nav.episode_ended()
    assert nav.gp.lengthscale.tolist() == pytest.approx([nav.ls1, nav.ls1, 2 * nav.ls1, 2 * nav.ls1])
    # With stored_sigma a stored value has an interval, so EI may try it again; without, it is known for good.
    import hrlkit.plugins.learners.vnav as vnav_module

    real = vnav_module.expected_improvement
    stands = h.simulator.stand_nodes
    t = stands[0]
    for sigma in (0.0, 0.5):
        h = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml", [f"tasks.Navigate.learner.params.stored_sigma={sigma}"])
        nav, node = h.nodes["Navigate"].learner, h.nodes["Navigate"]
        base = h.augment(h.simulator.reset(np.random.default_rng(0), None))
        for c in (n for n in range(1, 62) if n not in stands):
            s = tuple(c if i == nav.loc_index else v for i, v in enumerate(base))
            actions = node.child_actions(s, (t,))
            if len(actions) >= 2 and t not in [nav._waypoint(a) for a in actions]:
                break
        for j, a in enumerate(actions):
            nav._write(nav._waypoint(a), t, -130.0 if j == 0 else -100.0)
        nav.flush()
        seen: list = []

        def recording(q, sd, best, eps, seen=seen, real=real):
            seen.append(np.array(sd))
            return real(q, sd, best, eps)

        monkeypatch.setattr(vnav_module, "expected_improvement", recording)
        nav.choose(s, (t,), actions, np.random.default_rng(0), False)
        monkeypatch.undo()
        assert seen[0] == pytest.approx(np.full(len(actions), sigma * nav.gp.scale)), sigma
