"""`hrlkit experiment cities`: the unchanged Vancouver hierarchies on generated cities of other scales.

A hierarchy made for one map must work on any: this experiment generates
grid cities (``hrlkit map generate``) from 9 to 100 intersections and 60 to
400 m blocks, some with every inner street one-way, and trains
``vancouver.yaml`` (the driving taxi) and ``vancouver_hop.yaml`` (hop mode)
on each with their shipped settings, changing nothing but the map. Each run
is judged against the exact optimum of its own evaluation starts (shortest
driving times on that map); the table gives, per city and file, the final
greedy return as a share of it (median, worst seed), how many seeds ended
at 95 % or more, and the simulated hours after which every later evaluation
stayed at 90 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import hrlkit
from hrlkit.experiment import HIERARCHIES, Arm, hours_to_fraction, run_arms, stats, write_summary

#: name -> (blocks, block length range m, one-way fraction of inner streets, stands, seed)
CITIES = {
    "small 3x3": ((3, 3), (100.0, 140.0), 0.5, 6, 6),
    "wide 4x3": ((4, 3), (300.0, 400.0), 0.5, 6, 4),
    "long 5x4": ((5, 4), (150.0, 250.0), 0.5, 8, 3),
    "80 m 6x5": ((6, 5), (80.0, 80.0), 0.5, 8, 1),
    "dense 8x6": ((8, 6), (60.0, 70.0), 0.5, 8, 2),
    "one-way 7x7": ((7, 7), (60.0, 90.0), 1.0, 10, 8),
    "one-way 80 m 10x8": ((10, 8), (80.0, 80.0), 1.0, 12, 7),
    "large 9x9": ((9, 9), (60.0, 100.0), 0.5, 10, 5),
}
FILES = {"drive": "vancouver.yaml", "hop": "vancouver_hop.yaml"}
GOAL = 0.95


@dataclass(frozen=True)
class CitiesSettings:
    seeds: int = hrlkit.setting(10, "seeds per city and file")
    methods: str = hrlkit.setting("drive,hop", "which hierarchies: drive (vancouver.yaml), hop (vancouver_hop.yaml)")
    quick: bool = hrlkit.setting(False, "three cities, 100 episodes (smoke test)")


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    from hrlkit.plugins.city import write_city

    s = CitiesSettings(**settings)
    chosen = [f.strip() for f in s.methods.split(",") if f.strip()]
    unknown = [f for f in chosen if f not in FILES]
    if unknown:
        raise hrlkit.RunError(f"--methods: unknown {', '.join(unknown)}; allowed: {', '.join(FILES)}")
    out_dir = Path(out_dir)
    maps = out_dir / "maps"
    maps.mkdir(parents=True, exist_ok=True)
    cities = dict(list(CITIES.items())[:3]) if s.quick else CITIES
    facts, arms = {}, []
    for name, (blocks, lengths, oneway, stands, seed) in cities.items():
        path = maps / f"{name.replace(' ', '_')}.yaml"
        path.unlink(missing_ok=True)  # the same arguments give the same city
        city = write_city(
            path, blocks=blocks, block_length=lengths, oneway_fraction=oneway, stands=stands, seed=seed, name=name
        )
        facts[name] = {
            "nodes": city.n_nodes,
            "stands": city.n_stands,
            "block_m": f"{lengths[0]:g}..{lengths[1]:g}",
            "median_street_m": city.median_street_length(),
            "oneway_edges": city.n_oneway_edges(),
        }
        for kind in chosen:
            extra = ["training.episodes=100"] if s.quick else []
            arms.append(Arm(name, kind, HIERARCHIES / FILES[kind], [f"simulator.params.map_file={path}"] + extra))
    per_arm = run_arms(arms, s.seeds, out_dir, jobs)
    table, brief = {}, {}
    for entry in per_arm.values():
        arm, runs = entry["arm"], entry["runs"]
        shares, hours = [], []
        for r in runs:
            sm = r["summary"]
            best = sm.get("optimal_return_of_eval") or sm["optimal_return"]
            shares.append(sm["final_eval_return"] / best)
            hours.append(hours_to_fraction(r["curve"], 0.9 * best))
        row = {
            **facts[arm.domain],
            "final_share": stats(shares),
            "seeds_at_goal": sum(x >= GOAL for x in shares),
            "hours_to_90pct": stats(hours),
            "warnings": sum(bool(r["summary"]["warnings"]) for r in runs),
        }
        table[arm.label] = row
        h = row["hours_to_90pct"]
        brief[arm.label] = {
            "nodes": row["nodes"],
            "block_m": row["block_m"],
            "median_final_pct": round(100 * row["final_share"]["median"], 1),
            "worst_final_pct": round(100 * row["final_share"]["min"], 1),
            f"seeds_at_{GOAL:.0%}": f"{row['seeds_at_goal']}/{len(runs)}",
            "median_hours_to_90pct": None if h.get("median") is None else round(h["median"], 2),
            "runs_with_warnings": row["warnings"],
        }
    write_summary(out_dir, {"experiment": "cities", "seeds": s.seeds, "goal": GOAL, "cities": facts, "table": table})
    return {"table": brief}
