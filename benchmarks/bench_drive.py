"""Live Drive steps of the numpy car: the per-step path before, one car in floats, and many cars at once.

    python benchmarks/bench_drive.py [--steps 400] [--rounds 5] [--cars 64] [--baseline FILE]

Rows, in microseconds per Drive step (one 0.3 s control step, 12 substeps of 25 ms), run interleaved
(each round runs every row once, the order rotated by one each round) with medians over rounds:

- ``numpy, one car``: what a live Drive step did before, the vectorised car stepped with a batch of one
  (the state copied in and read back, as ``CityDrive`` did);
- ``floats, one car``: ``NumpyVehicle.step_one``, the same equations in Python floats;
- ``CityDrive live``: a whole live step of the driving taxi on the Vancouver map (the float car, arrival
  and parking checks) with Follow's commands, as a learner sees it;
- ``CityDrive atlas``: the same drive replayed from the recorded legs, the fast path of ``driving: atlas``;
- ``batched, per car``: ``--cars`` cars stepped together by the vectorised car, divided by the cars;
- with ``--baseline FILE`` (another version of ``vehicle_numpy.py``, e.g. ``git show
  REV:plugins/car/vehicle_numpy.py > old.py``), ``batched, per car, baseline``: the same with that file's car.

Every row drives the commands Follow gives on a drive through the first streets of the map (the atlas
row its own, which the recorded legs replay).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import time

import numpy as np

from hrlkit.loader import load_hierarchy
from hrlkit.plugins.car.vehicle_numpy import NumpyVehicle
from hrlkit.plugins.city.drive import DRIVE, CityDrive


def _commands(sim: CityDrive, follow, steps: int) -> list:
    """Follow's (steer, throttle) on a drive through the map's streets."""
    rng = np.random.default_rng(0)
    s = sim.reset(rng, start=(1, 1, 2))
    cmds, wp = [], sim.adjacent(1)[0]
    while len(cmds) < steps:
        _, args = follow.act(s, (wp,), rng)
        cmds.append(tuple(float(a) for a in args))
        s, _, _, _ = sim.step(DRIVE, args)
        if s[0] == wp:
            wp = sim.adjacent(wp)[-1]
    return cmds


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cars", type=int, default=64)
    ap.add_argument("--baseline", help="another vehicle_numpy.py whose batched car gets a row of its own")
    args = ap.parse_args()
    h = load_hierarchy("vancouver", overrides=["simulator.params.driving=live"])
    live: CityDrive = h.simulator
    follow = h.nodes["Follow"].behaviour
    cmds = _commands(live, follow, args.steps)
    ha = load_hierarchy("vancouver")
    atlas: CityDrive = ha.simulator
    atlas_cmds = _commands(atlas, ha.nodes["Follow"].behaviour, args.steps)  # its own: the recorded ones
    one = NumpyVehicle(live.car_name, batch=1, substep=live.substep)
    many = NumpyVehicle(live.car_name, batch=args.cars, substep=live.substep)
    dt = live.step_seconds
    state0 = tuple(0.0 for _ in NumpyVehicle.STATE)

    def numpy_one():
        phys = np.array(state0)
        for steer, thr in cmds:
            for j, name in enumerate(NumpyVehicle.STATE):
                getattr(one, name)[0] = phys[j]
            one.step(np.array([steer]), np.array([thr]), dt)
            phys = np.stack([getattr(one, name) for name in NumpyVehicle.STATE], axis=1)[0]
        return len(cmds)

    def floats_one():
        st = state0
        for steer, thr in cmds:
            st = one.step_one(st, steer, thr, dt)
        return len(cmds)

    def drive(sim, commands):
        def run():
            sim.reset(np.random.default_rng(0), start=(1, 1, 2))
            for c in commands:
                sim.step(DRIVE, c)
            return len(commands)

        return run

    def batched(cars):
        def run():
            cars.reset(np.zeros(args.cars), np.zeros((args.cars, 2)))
            for steer, thr in cmds:
                cars.step(np.full(args.cars, steer), np.full(args.cars, thr), dt)
            return len(cmds) * args.cars

        return run

    rows = {
        "numpy, one car": numpy_one,
        "floats, one car": floats_one,
        "CityDrive live": drive(live, cmds),
        "CityDrive atlas": drive(atlas, atlas_cmds),
        f"batched, per car ({args.cars} cars)": batched(many),
    }
    if args.baseline:
        spec = importlib.util.spec_from_file_location("hrlkit.plugins.car.baseline_vehicle", args.baseline)
        assert spec is not None and spec.loader is not None, args.baseline
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        old = module.NumpyVehicle(live.car_name, batch=args.cars, substep=live.substep)
        rows[f"batched, per car ({args.cars} cars), baseline"] = batched(old)
    times: dict[str, list[float]] = {k: [] for k in rows}
    names = list(rows)
    for r in range(args.rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            t0 = time.perf_counter()
            n = rows[name]()
            times[name].append((time.perf_counter() - t0) / n * 1e6)
    med = {k: round(float(np.median(v)), 2) for k, v in times.items()}
    before, now = med["numpy, one car"], med["floats, one car"]
    out = {
        "us_per_drive_step": med,
        "floats / numpy (one car)": round(before / now, 1),
        "CityDrive live / atlas": round(med["CityDrive live"] / med["CityDrive atlas"], 1),
        **({"batched / baseline": round(med[names[4]] / med[names[5]], 3)} if args.baseline else {}),
        "goal: live step <= 150 us": med["CityDrive live"] <= 150.0,
        "goal: batched <= 20 us per car-step": med[f"batched, per car ({args.cars} cars)"] <= 20.0,
        "steps": len(cmds),
        "rounds": args.rounds,
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
