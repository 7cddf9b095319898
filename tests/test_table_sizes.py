"""The full table (thesis Table 2.1): what a learner could store, beside what it stored."""

from __future__ import annotations

import hrlkit
from hrlkit.exact import full_table_sizes
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.city import write_city


def _stored(run) -> dict:
    return {name: n.learner.stored_values() for name, n in run.hierarchy.nodes.items() if n.learner is not None}


def test_the_flat_taxi_table_is_every_reachable_state_times_six_actions():
    h = load_hierarchy("taxi5x5_flat")
    full = full_table_sizes(h, h.simulator.model())
    # 25 cells x (4 stands x 3 other destinations + 4 destinations with the passenger aboard), none over yet.
    assert full["Root"] == 25 * (4 * 3 + 4) * 6
    assert {full[a] for a in ("North", "South", "East", "West", "Pickup", "Putdown")} == {1}


def test_what_a_learner_stores_is_part_of_its_full_table():
    """Trained long enough to visit nearly everything: every learner within its full table, most of it filled."""
    for source, steps in (("taxi5x5_flat", 60_000), ("taxi5x5", 30_000)):
        run = hrlkit.train(source, training__steps=steps, training__eval_every_steps=0, seed=1)
        h = run.hierarchy
        full = full_table_sizes(h, h.simulator.model())
        stored = _stored(run)
        for name, n in stored.items():
            assert n <= full[name], (source, name, n, full[name])
        assert sum(stored.values()) >= 0.8 * sum(full.values())


def test_without_a_model_the_declared_ranges_are_counted(tmp_path):
    """A generated city in hop mode (no transition model): every combination of the declared variables."""
    write_city(tmp_path / "city.yaml", blocks=(3, 3), block_length=(80.0, 200.0), oneway_fraction=0.0, stands=3, seed=4)
    h = load_hierarchy("vancouver_hop_flat", overrides=[f"simulator.params.map_file={tmp_path / 'city.yaml'}"])
    assert h.simulator.model() is None
    full = full_table_sizes(h)
    run = hrlkit.train(
        "vancouver_hop_flat",
        simulator__params__map_file=str(tmp_path / "city.yaml"),
        training__steps=20_000,
        training__episodes=None,
        training__eval_every_steps=0,
    )
    stored = _stored(run)
    assert 0 < stored["Root"] <= full["Root"]
    nodes = h.simulator.n_nodes
    assert full["Root"] > nodes * 3 * 3  # at least a value per place, passenger place and destination
