"""The fleet world's hook: the ``hrlkit fleet`` command."""

from __future__ import annotations

import json
from pathlib import Path

import hrlkit

from .fleet import Fleet, FleetSettings
from .runs import FleetFolder, replay


def fleet_arguments(parser) -> None:
    parser.add_argument(
        "file", help="a city hierarchy: hop mode (e.g. vancouver_hop) or the driving taxi (vancouver: live cars)"
    )
    parser.add_argument("--taxis", type=int, default=4, help="taxis in the city, 1-16 (default 4)")
    parser.add_argument(
        "--share", default="all", help="all (one set of learners), none (one per taxi) or tasks, e.g. Navigate"
    )
    parser.add_argument("--hours", type=float, default=0.3, help="fleet-hours of learning (city time, default 0.3)")
    parser.add_argument("--eval-every", type=float, default=0.05, help="fleet-hours between evaluations (0.05)")
    parser.add_argument("--eval-hours", type=float, default=1.0, help="city hours of each evaluation (default 1)")
    parser.add_argument("--load", type=float, default=1.5, help="passengers per hour / what the fleet carries (1.5)")
    parser.add_argument("--seed", type=int, default=0, help="the learners', the city's and the passengers' seed")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a setting of the hierarchy file (repeatable)")  # fmt: skip
    parser.add_argument("--out", help="a .gif (or .mp4) of the greedy fleet after learning, 0.1 city hours")
    parser.add_argument("--json", action="store_true", help="print the evaluations as JSON")
    parser.add_argument(
        "--run-dir",
        help="write a run folder (evaluations.csv, policy.pkl after each evaluation; hrlkit replay draws it)",
    )
    parser.add_argument("--force", action="store_true", help="with --run-dir: replace an hrlkit run folder there")


def fleet_command(args) -> int:
    """``hrlkit fleet FILE``: a fleet learns for --hours; each evaluation beside the oracle fleet's."""
    for name, value, low in (("--hours", args.hours, 0.0), ("--eval-every", args.eval_every, 0.0)):
        if not value > low:
            raise hrlkit.RunError(f"{name} must be above {low:g}, got {value:g}")
    if not 1 <= args.taxis <= 16:
        raise hrlkit.RunError(f"--taxis: a fleet has 1 to 16 taxis, got {args.taxis}")
    if not args.eval_hours > 0.0:
        raise hrlkit.RunError(f"--eval-hours must be above 0, got {args.eval_hours:g}")
    out = Path(args.out) if args.out else None
    if out is not None:
        if out.suffix.lower() not in (".gif", ".mp4"):
            raise hrlkit.RunError(f"--out {out}: write a .gif or an .mp4 file")
        if out.exists():
            raise hrlkit.RunError(f"--out {out} exists; hrlkit fleet does not overwrite files")
        if not out.parent.is_dir():
            raise hrlkit.RunError(f"--out {out}: no folder {out.parent}")
    settings = FleetSettings(taxis=args.taxis, share=args.share, load=args.load)
    fleet = Fleet(args.file, args.sets, settings, seed=args.seed)
    stream = 1000 + args.seed
    rows = []
    folder = None
    try:
        if args.run_dir:
            folder = FleetFolder(
                args.run_dir, fleet, args.file, list(args.sets), args.force, stream=stream, eval_hours=args.eval_hours
            )
        oracle = fleet.evaluate_oracle(args.eval_hours, stream)
        if not args.json:
            world = "live cars in one batch, rules of the road" if fleet.physics else "hops"
            rate = f"{fleet.passengers_per_hour:.1f} passengers per hour"
            print(f"{args.taxis} taxis ({world}), share {args.share}, {rate}")
            print(f"oracle fleet: {oracle['deliveries_per_hour']:.1f} deliveries per hour")
            print(
                f"{'fleet-hours':>11s} {'deliveries/h':>12s} {'of oracle':>9s} {'mean wait s':>11s} {'abandoned':>9s}"
            )
        k = 0
        while fleet.fleet_hours < args.hours - 1e-9:
            k += 1
            fleet.train(min(k * args.eval_every, args.hours) - fleet.fleet_hours)
            r = fleet.evaluate(args.eval_hours, stream)
            share = r["deliveries_per_hour"] / oracle["deliveries_per_hour"] if oracle["deliveries_per_hour"] else 0.0
            rows.append({"fleet_hours": round(fleet.fleet_hours, 4), **r, "of_oracle": share})
            if folder is not None:
                folder.evaluated(rows[-1], oracle)
            if not args.json:
                wait = "-" if r["mean_wait_s"] is None else f"{r['mean_wait_s']:.0f}"
                print(f"{fleet.fleet_hours:11.3f} {r['deliveries_per_hour']:12.1f} {share:9.1%} {wait:>11s} "
                      f"{r['abandoned']:9d}")  # fmt: skip
        drawn = fleet.animate(out, 0.1, stream) if out is not None else None
    finally:
        fleet.close()
        if folder is not None:
            folder.close()
    if args.json:
        run_dir = str(folder.root) if folder is not None else None
        print(json.dumps({"oracle": oracle, "evaluations": rows, "animation": drawn, "run_dir": run_dir}, indent=2))
    elif drawn is not None:
        print(f"drawn: {out} ({drawn['frames']} frames)")
    if folder is not None and not args.json:
        print(f"run folder: {folder.root} (hrlkit replay {folder.root} --out FILE.gif draws it)")
    return 0


@hrlkit.hookimpl
def register_commands():
    return [
        hrlkit.Command(
            "fleet",
            "several taxis in one city learn a city hierarchy: deliveries per hour against an oracle fleet",
            fleet_arguments,
            fleet_command,
            replay=replay,
        )
    ]
