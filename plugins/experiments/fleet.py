"""`hrlkit experiment fleet`: taxis that share what they learn against taxis that learn alone (thesis §5.2).

Every taxi of the fleet runs the hop-mode Vancouver hierarchy
(``hierarchies/vancouver_hop.yaml``) in one city (:mod:`hrlkit.plugins.fleet`),
with one of two learners: the file's own (V_Nav for Navigate, MAXQ-Q above
it), which needs about two trips, and MB-MAXQ everywhere, which needs
about 15 hours of one taxi's driving. At N = 1, 4 and 8 taxis the fleet
learns either with one set of learners for all (``share: all``) or one per
taxi (``none``); at N = 8 also with one Navigate learner for the fleet and
the tasks above it per taxi (``share: Navigate``). On a grid of fleet-hours
(city time spent learning) the greedy fleet is evaluated for an hour on a
fixed passenger stream from fixed intersections, and so is the oracle fleet
(the same dispatcher and stream, shortest paths): deliveries per hour
against the oracle's. Per run: the fleet-hours after which every later
evaluation delivers at least 90 % of the oracle's passengers per hour.
A method is ``LEARNER: FLEET``, e.g. ``MB-MAXQ: 8 taxis shared``. The
learner ``V_Nav on the car`` runs ``hierarchies/vancouver.yaml`` instead:
every taxi a live numpy car driven by Follow, all cars stepped in one batch
under the rules of the road (:mod:`hrlkit.plugins.fleet.driving`), against
an oracle fleet that follows the shortest routes by street length under the
same rules.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from pathlib import Path

import hrlkit
from hrlkit.experiment import HIERARCHIES, common_overrides, first_holding, stats, write_summary
from hrlkit.parallel import run_parallel
from hrlkit.plotting import plot_curves

FILE = HIERARCHIES / "vancouver_hop.yaml"
#: The driving taxi: every taxi a live car, all stepped in one batch under the rules of the road.
CAR_FILE = HIERARCHIES / "vancouver.yaml"
FRACTION = 0.9
#: learner -> (the hierarchy file, its overrides, the fleet-hours at which the greedy fleet is evaluated).
LEARNERS = {
    "V_Nav": (FILE, [], (0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2, 0.25, 0.3)),
    "MB-MAXQ": (
        FILE,
        ["defaults.learner=mb_maxq", "tasks.Navigate.learner=mb_maxq"],
        (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 20.0, 24.0),
    ),
    "V_Nav on the car": (CAR_FILE, [], (0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3)),
    "MB-MAXQ on the car": (
        CAR_FILE,
        ["defaults.learner=mb_maxq", "tasks.Navigate.learner=mb_maxq"],
        (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0),
    ),
}
#: Each evaluation, and the oracle's: this many city hours of the same passenger stream.
EVAL_HOURS = 1.0
#: Passengers per hour in units of what the fleet carries on one-taxi oracle trips: someone nearly always waits.
LOAD = 1.5
#: The fleets: (taxis, share).
FLEETS = {
    "1 taxi": (1, "all"),
    "4 taxis shared": (4, "all"),
    "4 taxis independent": (4, "none"),
    "8 taxis shared": (8, "all"),
    "8 taxis independent": (8, "none"),
    "8 taxis share Navigate": (8, "Navigate"),  # one Navigate learner for the fleet, a Get, a Put and a Root each
}
#: The methods: every learner with every fleet.
METHODS = {f"{lr}: {fleet}": (lr, fleet) for lr in LEARNERS for fleet in FLEETS}


@dataclass(frozen=True)
class FleetExperimentSettings:
    seeds: int = hrlkit.setting(10, "seeds per fleet")
    quick: bool = hrlkit.setting(False, "the fleets of 1 and 4 taxis, three evaluations, one seed (smoke test)")
    methods: str = hrlkit.setting(",".join(METHODS), "comma-separated subset of the methods (LEARNER: FLEET)")


def _job(
    file: str,
    taxis: int,
    share: str,
    seed: int,
    grid: list[float],
    eval_hours: float,
    load: float,
    overrides: list[str],
) -> dict:
    """One fleet, one seed: its evaluations on the grid and the oracle's on the same stream."""
    from hrlkit.plugins.fleet import Fleet, FleetSettings

    sets = overrides + common_overrides()
    fleet = Fleet(file, sets, FleetSettings(taxis=taxis, share=share, load=load), seed=seed)
    stream = 1000 + seed  # the evaluations' passengers and intersections: the same at every point of the run
    try:
        oracle = fleet.evaluate_oracle(eval_hours, stream)
        curve = []
        for hours in grid:
            fleet.train(hours - fleet.fleet_hours)
            r = fleet.evaluate(eval_hours, stream)
            curve.append((hours, r["deliveries_per_hour"], r["mean_wait_s"], r["abandoned"]))
    finally:
        fleet.close()
    return {"oracle": oracle, "curve": curve, "passengers_per_hour": fleet.passengers_per_hour}


def hours_holding(curve: list, level: float) -> float | None:
    """The fleet-hours of the first evaluation from which every later one delivers ≥ level per hour."""
    return first_holding(((hours, per_hour) for hours, per_hour, *_ in curve), level)


def run(out_dir: Path, jobs: int | None = None, **settings) -> dict:
    s = FleetExperimentSettings(**settings)
    chosen = [m.strip() for m in s.methods.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in METHODS]
    if unknown:
        raise hrlkit.RunError(f"--methods: unknown method(s) {', '.join(unknown)}; allowed: {', '.join(METHODS)}")
    seeds = 1 if s.quick else s.seeds
    if s.quick:
        chosen = [m for m in chosen if m.startswith("V_Nav:") and FLEETS[METHODS[m][1]][0] <= 4] or chosen[:1]

    def grid_of(method: str) -> list[float]:
        points = list(LEARNERS[METHODS[method][0]][2])
        return points[1:6:2] if s.quick else points

    plan = [(m, seed) for m in chosen for seed in range(seeds)]
    args = [
        dict(
            file=str(LEARNERS[METHODS[m][0]][0]),
            taxis=FLEETS[METHODS[m][1]][0],
            share=FLEETS[METHODS[m][1]][1],
            seed=k,
            grid=grid_of(m),
            eval_hours=EVAL_HOURS,
            load=LOAD,
            overrides=list(LEARNERS[METHODS[m][0]][1]),
        )
        for m, k in plan
    ]
    results = run_parallel(_job, args, jobs)
    table: dict[str, dict] = {}
    curves: dict[str, dict[str, list[tuple[float, float]]]] = {lr: {} for lr in LEARNERS}
    for label in chosen:
        learner, fleet_name = METHODS[label]
        n, share = FLEETS[fleet_name]
        grid = grid_of(label)
        runs = [res for (m, _), res in zip(plan, results) if m == label]
        held, final, final_wait, ratio = [], [], [], []
        for res in runs:
            target = res["oracle"]["deliveries_per_hour"]
            held.append(hours_holding(res["curve"], FRACTION * target))
            final.append(res["curve"][-1][1])
            final_wait.append(res["curve"][-1][2])
            ratio.append([(h, d / target) for h, d, *_ in res["curve"]])
        table[label] = {
            "taxis": n,
            "share": share,
            "fleet_hours_to_90pct": stats(held),
            "taxi_hours_to_90pct": stats([None if h is None else h * n for h in held]),
            "final_deliveries_per_hour": stats(final),
            "oracle_deliveries_per_hour": stats([r["oracle"]["deliveries_per_hour"] for r in runs]),
            "final_mean_wait_s": stats(final_wait),
            "oracle_mean_wait_s": stats([r["oracle"]["mean_wait_s"] for r in runs]),
            "passengers_per_hour": runs[0]["passengers_per_hour"],
            "fleet_hours_each": held,
        }
        curves[learner][fleet_name] = [(h, statistics.fmean(r[k][1] for r in ratio)) for k, h in enumerate(grid)]
    speedups = {}
    for lr in LEARNERS:
        for n in (4, 8):
            a = table.get(f"{lr}: {n} taxis independent")
            for other in ("shared", "share Navigate"):
                b = table.get(f"{lr}: {n} taxis {other}")
                if a and b and a["fleet_hours_to_90pct"].get("median") and b["fleet_hours_to_90pct"].get("median"):
                    speedups[f"{lr}, N={n}: independent / {other} (median fleet-hours to 90 %)"] = round(
                        a["fleet_hours_to_90pct"]["median"] / b["fleet_hours_to_90pct"]["median"], 2
                    )
    for lr, lines in curves.items():
        if lines:
            plot_curves(
                lines,
                Path(out_dir) / f"deliveries_vs_fleet_hours_{lr.lower().replace('-', '_').replace(' ', '_')}.png",
                "fleet-hours of learning (city time)",
                f"deliveries per hour / the oracle's (mean of {seeds} seeds)",
                f"Vancouver, {lr}: shared vs independent taxis",
                hline=FRACTION,
                hline_label="goal",
                logx=True,
            )
    gif = _animate(Path(out_dir) / "fleet.gif", chosen, grid_of)
    summary = {
        "experiment": "fleet",
        "animation": gif,
        "seeds": seeds,
        "grid_fleet_hours": {m: grid_of(m) for m in chosen},
        "eval_hours": EVAL_HOURS,
        "load": LOAD,
        "fraction": FRACTION,
        "table": table,
        "speedups": speedups,
        "curves": {lr: lines for lr, lines in curves.items() if lines},  # mean deliveries / the oracle's
    }
    write_summary(out_dir, summary)
    brief = {
        label: {
            "seeds holding 90 %": f"{v['fleet_hours_to_90pct']['n_reached']}/{v['fleet_hours_to_90pct']['n']}",
            "median fleet-hours to 90 %": _round(v["fleet_hours_to_90pct"].get("median"), 3),
            "median final deliveries/h": _round(v["final_deliveries_per_hour"].get("median"), 1),
            "median oracle deliveries/h": _round(v["oracle_deliveries_per_hour"].get("median"), 1),
        }
        for label, v in table.items()
    }
    return {"table": {"fleets": brief, "speedups": speedups}}


def _animate(out: Path, chosen: list[str], grid_of) -> dict | None:
    """The largest shared fleet of seed 0 at the end of its grid: 0.1 h of its greedy driving as a GIF."""
    from hrlkit.plugins.fleet import Fleet, FleetSettings

    shared = [m for m in chosen if FLEETS[METHODS[m][1]][1] == "all"]
    if not shared:
        return None
    method = max(shared, key=lambda m: FLEETS[METHODS[m][1]][0])
    taxis = FLEETS[METHODS[method][1]][0]
    file, overrides, _ = LEARNERS[METHODS[method][0]]
    settings = FleetSettings(taxis=taxis, share="all", load=LOAD)
    fleet = Fleet(file, list(overrides) + common_overrides(), settings, seed=0)
    try:
        fleet.train(grid_of(method)[-1])
        return {"file": out.name, "method": method, **fleet.animate(out, 0.1, seed=1000, frame_seconds=4.0)}
    finally:
        fleet.close()


def _round(x, digits: int):
    return None if x is None else round(x, digits)
