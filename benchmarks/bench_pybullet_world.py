"""The pybullet car: many cars in one physics world against one world per car.

    python benchmarks/bench_pybullet_world.py [--cars 10] [--steps 300] [--rounds 5]

``PybulletVehicle`` gives every car its own ``BulletClient``. Could one client with many bodies (one
``stepSimulation`` for the batch) step a batch faster? Rows, in microseconds per car and physics step
(1/120 s), medians of interleaved rounds:

- ``stepSimulation, a world per car``: one car's world stepped alone, times the cars;
- ``stepSimulation, one world``: ``--cars`` cars (apart, as bodies of one world) stepped together;
- ``the car's forces (Python)``: what ``_physics_step`` spends besides stepping (springs, drive, brakes,
  drag through pybullet's per-body calls), which stays per car in either layout;
- ``PybulletVehicle.step, world=own`` and ``world=shared``: the whole control step (0.3 s) of ``--cars``
  cars driving, per car, as a user of ``PybulletVehicle(world=...)`` gets it.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cars", type=int, default=10)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    import pybullet as pb

    from hrlkit.plugins.car import PybulletVehicle

    alone = PybulletVehicle("race", batch=1)
    shared = PybulletVehicle("race", batch=1)
    car, world = alone.cars[0], shared.cars[0].client
    for k in range(1, args.cars):  # more bodies in the second car's world, 10 m apart, joints free as built
        body = world.loadURDF(
            car.urdf_path, [0.0, 10.0 * k, car.p.cg_height], [0, 0, 0, 1], flags=pb.URDF_USE_INERTIA_FROM_FILE
        )
        joints = list(range(world.getNumJoints(body)))
        world.setJointMotorControlArray(body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints))
    for _ in range(200):
        world.stepSimulation()

    def per_world() -> float:
        t = time.perf_counter()
        for _ in range(args.steps):
            car.client.stepSimulation()
        return (time.perf_counter() - t) / args.steps

    def one_world() -> float:
        t = time.perf_counter()
        for _ in range(args.steps):
            world.stepSimulation()
        return (time.perf_counter() - t) / args.steps / args.cars

    def forces() -> float:
        t = time.perf_counter()
        for _ in range(args.steps):
            car._physics_step(0.0, 0.5)
        return (time.perf_counter() - t) / args.steps - per_world_last[0]

    fleets = {w: PybulletVehicle("race", batch=args.cars, world=w) for w in ("own", "shared")}
    controls = max(1, args.steps // 36)  # control steps of 0.3 s, 36 physics steps each

    def whole(world: str):
        def run() -> float:
            v = fleets[world]
            v.reset(np.zeros(args.cars), np.column_stack([np.zeros(args.cars), 10.0 * np.arange(args.cars)]))
            t = time.perf_counter()
            for _ in range(controls):
                v.step(np.full(args.cars, 0.1), np.ones(args.cars), 0.3)
            return (time.perf_counter() - t) / controls / args.cars / 36  # per car and physics step

        return run

    per_world_last = [0.0]
    rows: dict[str, list[float]] = {"stepSimulation, a world per car": [], "stepSimulation, one world": []}
    rows["the car's forces (Python)"] = []
    steps = {"PybulletVehicle.step, world=own": whole("own"), "PybulletVehicle.step, world=shared": whole("shared")}
    for name in steps:
        rows[name] = []
    for r in range(args.rounds):
        per_world_last[0] = per_world()
        rows["stepSimulation, a world per car"].append(per_world_last[0])
        rows["stepSimulation, one world"].append(one_world())
        rows["the car's forces (Python)"].append(forces())
        for name in list(steps)[r % 2 :] + list(steps)[: r % 2]:
            rows[name].append(steps[name]())
    out = {name: round(float(np.median(v)) * 1e6, 2) for name, v in rows.items()}
    out["one world / a world per car"] = round(
        out["stepSimulation, one world"] / out["stepSimulation, a world per car"], 3
    )
    out["PybulletVehicle.step: shared / own"] = round(
        out["PybulletVehicle.step, world=shared"] / out["PybulletVehicle.step, world=own"], 3
    )
    for v in fleets.values():
        v.close()
    out.update(cars=args.cars, machine=f"{platform.machine()}, {platform.python_version()}")
    print(json.dumps(out, indent=2))
    alone.close()
    shared.close()


if __name__ == "__main__":
    main()
