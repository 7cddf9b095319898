"""The ``hrlkit`` command line.

    hrlkit run FILE [--run-id ID] [--results-dir DIR] [--seed N] [--resume | --force] [--set KEY=VALUE ...]
    hrlkit validate FILE...
    hrlkit show FILE [--dot]
    hrlkit plugins [--json | --schema]
    hrlkit evaluate RUN_DIR [--episodes N] [--json]
    hrlkit plot RUN_DIR
    hrlkit experiment NAME [--seeds K] [--results-dir DIR] [--jobs J] [--quick] [--executor local|ray] [--address A]
    hrlkit sweep FILE --grid KEY=V1,V2,... [--grid ...] [--set KEY=VALUE ...] [--seeds K] [--executor local|ray]
    hrlkit optimize FUNCTION [--evals N] [--seed S] [--dim D] [--random] [--set KEY=VALUE ...] [--json]

Plugins add commands of their own (``register_commands``), e.g. the city
world's ``hrlkit map FILE [--out PNG]``.

User errors print one line per problem and exit with status 2; set
HRLKIT_TRACEBACK=1 for a full traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from collections.abc import Iterable
from pathlib import Path
from typing import NoReturn

from . import __version__
from .components import Command
from .errors import HrlkitError, PluginError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        import re

        from .errors import did_you_mean

        wrong = re.search(r"argument COMMAND: invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if wrong:  # a mistyped command: the nearest one, then the list
            choices = re.findall(r"'([^']*)'", wrong.group(2))
            message = (
                f"unknown command '{wrong.group(1)}'{did_you_mean(wrong.group(1), choices)}; commands: "
                + ", ".join(choices)
            )
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


#: The commands of the engine itself; a plugin command may not take one of these names.
CORE_COMMANDS = (
    "run",
    "train",
    "validate",
    "check",
    "init",
    "export",
    "show",
    "plugins",
    "evaluate",
    "replay",
    "plot",
    "optimize",
    "experiment",
    "sweep",
)


def build_parser(commands: Iterable[Command] = ()) -> argparse.ArgumentParser:
    """The argument parser: the engine's commands, then ``commands`` from plugins."""
    p = _Parser(prog="hrlkit", description="Hierarchical reinforcement learning for game AI, driven by YAML.")
    p.add_argument("--version", action="version", version=f"hrlkit {__version__}")
    p.set_defaults(plugin_command=None)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    for name in ("run", "train"):
        r = sub.add_parser(name, help="train a hierarchy and write a run folder")
        r.add_argument("file", help="a hierarchy YAML file, or a run folder (with --resume: that run)")
        r.add_argument("--run-id", help="name of the run folder (default: NAME-seedN)")
        r.add_argument("--results-dir", default="runs", help="where run folders go (default: runs)")
        r.add_argument("--seed", type=int, help="override training.seed")
        g = r.add_mutually_exclusive_group()
        g.add_argument("--resume", action="store_true", help="continue an existing run from its checkpoint")
        g.add_argument("--force", action="store_true", help="overwrite an existing run")
        r.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a value of the file by dotted key, e.g. training.steps=5000",
        )
        r.add_argument("--quiet", action="store_true", help="no progress bar")
        r.add_argument("--json", action="store_true", help="print the summary as JSON")
        r.add_argument(
            "--no-check", action="store_true", help="skip the quick check of the abstractions (hrlkit check)"
        )

    x = sub.add_parser("export", help="write a run's greedy policy as one JSON file for a game (docs/export.md)")
    x.add_argument("run_dir")
    x.add_argument("--out", help="where to write it (default: RUN_DIR/policy.json)")

    i = sub.add_parser("init", help="start a game: a template's files in a new folder (gym, gym-waypoints, plugin)")
    i.add_argument("template", help="gym (flat Q on a Gymnasium env), gym-waypoints (a hierarchy), plugin (a package)")
    i.add_argument("dir", help="the folder to create (absent or empty)")
    i.add_argument("--name", help="the name of the game or package (default: the folder's name)")

    c = sub.add_parser(
        "check", help="test each task's state abstraction against the simulator (Dietterich's conditions)"
    )
    c.add_argument("files", nargs="+")
    c.add_argument(
        "--samples",
        type=int,
        default=20000,
        help="steps of random play where the simulator has no model (default 20000)",
    )
    c.add_argument("--seed", type=int, default=0, help="seed of the random play")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    v = sub.add_parser("validate", help="check hierarchy files and report every problem")
    v.add_argument("files", nargs="+")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    s = sub.add_parser("show", help="print a hierarchy as a tree, or as Graphviz dot")
    s.add_argument("file")
    s.add_argument("--dot", action="store_true", help="Graphviz dot (learned tasks bold, hard-coded dashed)")

    pl = sub.add_parser("plugins", help="list plugins and what they register")
    g = pl.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true")
    g.add_argument("--schema", action="store_true", help="every component and its parameters, as JSON")

    r = sub.add_parser("replay", help="draw a greedy episode of a run's policy as an animation (.gif or .mp4)")
    r.add_argument("run_dir")
    r.add_argument("--out", required=True, help="the animation to write: FILE.gif, or FILE.mp4 (needs ffmpeg)")
    r.add_argument(
        "--episode",
        type=int,
        default=1,
        help="start where the run's K-th evaluation episode starts (a fleet: its K-th passenger stream)",
    )
    r.add_argument("--fps", type=int, default=10, help="frames per second")

    e = sub.add_parser("evaluate", help="evaluate a run's learned policy greedily")
    e.add_argument("run_dir")
    e.add_argument(
        "--episodes",
        type=int,
        help="rollouts from sampled starts (default: exact on the simulator's model where it has one, else every "
        "start state, or 100)",
    )
    e.add_argument("--json", action="store_true")

    pt = sub.add_parser("plot", help="(re)draw a run's plots, or overlay several runs (folders of runs too)")
    pt.add_argument("run_dir", nargs="+", help="run folders, or folders that hold run folders (a results dir)")
    pt.add_argument("--out", help="several runs: the PNG to write (default: runs.png)")

    o = sub.add_parser("optimize", help="run the active-policy-search optimiser on a test function")
    o.add_argument("function", help="branin, hartmann6, sphere, levy or ackley")
    o.add_argument("--evals", type=int, default=85, help="evaluation budget (default 85)")
    o.add_argument("--seed", type=int, default=0)
    o.add_argument("--dim", type=int, default=15, help="dimension of sphere, levy and ackley (default 15)")
    o.add_argument("--random", action="store_true", help="also run random search with the same budget")
    o.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an optimiser setting (hrlkit.bayesopt.BOSettings), e.g. kernel=se or n_init=20",
    )
    o.add_argument("--json", action="store_true", help="print the curve as JSON")

    x = sub.add_parser("experiment", help="run a named experiment over several seeds")
    x.add_argument("name", nargs="?", help="the experiment (omit to list them)")
    x.add_argument("--seeds", type=int, default=None, help="number of seeds")
    x.add_argument("--results-dir", default="results", help="where the experiment folder goes")
    x.add_argument("--jobs", type=int, default=None, help="parallel processes (default: all cores)")
    x.add_argument("--quick", action="store_true", help="a small budget, for a smoke test")
    x.add_argument(
        "--executor",
        default="local",
        choices=("local", "ray"),
        help="where seeds run: local processes (default) or Ray",
    )
    x.add_argument(
        "--address",
        help="with --executor ray: the Ray cluster (ray.init address, e.g. auto or "
        "ray://host:10001); default: a Ray instance started on this machine",
    )
    x.add_argument("--sim", help="the simulator variant, for experiments that have one (e.g. follow: pybullet)")
    x.add_argument(
        "--methods",
        help="a comma-separated subset of the methods, for experiments that have the "
        "option (e.g. vancouver-hop: MB-MAXQ,MAXQ-Q)",
    )
    x.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a dotted KEY overrides a setting of every run of the experiment, e.g. training.seed=3; an "
        "undotted one sets one of the experiment's own settings, e.g. hop_steps=250000 (repeatable)",
    )
    x.add_argument(
        "--map",
        help="a city map file to run on instead of Vancouver, for experiments that take one "
        "(vancouver, vancouver-hop, policy-size; make one with hrlkit map generate)",
    )
    x.add_argument(
        "--hours",
        type=float,
        help="hours of simulated driving per run, for experiments that have the option (vancouver)",
    )

    w = sub.add_parser("sweep", help="train one hierarchy over a grid of --set values and several seeds")
    w.add_argument("file", help="a hierarchy YAML file")
    w.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a dotted key and the values it takes (or KEY=[YAML list]); the grid is their product",
    )
    w.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a fixed override for every point",
    )
    w.add_argument("--seeds", type=int, default=3, help="seeds per point (default: 3)")
    w.add_argument("--results-dir", default="results", help="where the sweep folder goes")
    w.add_argument("--name", help="the sweep folder's name (default: sweep-<file name>)")
    w.add_argument("--jobs", type=int, default=None, help="parallel processes (default: all cores)")
    w.add_argument("--executor", default="local", choices=("local", "ray"), help="where jobs run")
    w.add_argument("--address", help="with --executor ray: the Ray cluster address")

    for cmd in commands:
        if cmd.name in CORE_COMMANDS:
            raise PluginError(
                f"plugin '{cmd.plugin}' ({cmd.distribution}) registers command '{cmd.name}', which "
                f"is one of hrlkit's own"
            )
        c = sub.add_parser(cmd.name, help=cmd.help)
        cmd.arguments(c)
        c.set_defaults(plugin_command=cmd)
    return p


def _plugin_commands(argv: list[str]) -> list[Command]:
    """The plugins' commands; a broken plugin only matters if the command line needs one."""
    from .registry import get_registry

    try:
        return list(get_registry().commands.values())
    except PluginError:
        wanted = next((a for a in argv if not a.startswith("-")), None)
        if wanted is None or wanted in CORE_COMMANDS:
            return []  # the core command reports the plugin's error itself if it needs the registry
        raise


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser(_plugin_commands(argv)).parse_args(argv)
        return _dispatch(args)
    except HrlkitError as exc:
        if os.environ.get("HRLKIT_TRACEBACK"):
            traceback.print_exc()
        for line in str(exc).splitlines() or [type(exc).__name__]:
            line = line if ": error: " in line or line.startswith("error:") else f"error: {line}"
            print(line, file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("interrupted; the last checkpoint is kept (resume with --resume)", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:
        # A folder that cannot be made, a file that cannot be written: the user's environment, not a bug.
        if os.environ.get("HRLKIT_TRACEBACK"):
            traceback.print_exc()
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE


def _dispatch(args: argparse.Namespace) -> int:
    cmd = args.command
    plugin_command = args.plugin_command
    if plugin_command is not None:
        return int(plugin_command.guarded(f"command '{cmd}'", plugin_command.run, args) or 0)
    if cmd in ("run", "train"):
        return cmd_run(args)
    if cmd == "validate":
        return cmd_validate(args)
    if cmd == "check":
        return cmd_check(args)
    if cmd == "init":
        return cmd_init(args)
    if cmd == "export":
        from .export import export_run

        print(f"wrote {export_run(args.run_dir, args.out)}")
        return 0
    if cmd == "show":
        return cmd_show(args)
    if cmd == "plugins":
        return cmd_plugins(args)
    if cmd == "evaluate":
        return cmd_evaluate(args)
    if cmd == "replay":
        return cmd_replay(args)
    if cmd == "plot":
        return cmd_plot(args)
    if cmd == "experiment":
        return cmd_experiment(args)
    if cmd == "optimize":
        return cmd_optimize(args)
    if cmd == "sweep":
        return cmd_sweep(args)
    raise AssertionError(cmd)


def cmd_run(args: argparse.Namespace) -> int:
    from .errors import RunError
    from .job import train_run

    if args.seed is not None and args.seed < 0:
        raise RunError(f"--seed must be 0 or more, got {args.seed}")

    file, results_dir, run_id = args.file, args.results_dir, args.run_id
    folder = Path(file)
    if folder.is_dir() and (folder / "run.json").is_file():
        # A run folder: its own resolved configuration; with --resume (and no --run-id), that run itself.
        file = str(folder / "config.yaml")
        if args.resume and run_id is None:
            results_dir, run_id = str(folder.resolve().parent), folder.resolve().name
    result = train_run(
        file,
        args.overrides,
        results_dir,
        run_id,
        args.resume,
        args.force,
        progress=not args.quiet,
        seed=args.seed,
        on_note=lambda note: print(f"note: {note}", file=sys.stderr),
        check=not args.no_check,
    )
    summary = result["summary"]
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"run folder: {result['run_dir']}")
    keys = (
        "episodes",
        "primitive_steps",
        "sim_hours",
        "wall_seconds",
        "final_eval_return",
        "optimal_return",
        "steps_to_optimal",
        "policy_bytes",
    )
    for k in keys:
        if summary.get(k) is not None:
            extra = ""
            if k == "final_eval_return":
                if summary.get("final_eval_exact"):
                    extra = " (exact, on the simulator's model)"
                elif summary.get("final_eval_ci95") is not None:
                    extra = f" ± {summary['final_eval_ci95']:.4g} (95 %, {summary['evaluation_episodes']} rollouts)"
            print(f"  {k:18s} {summary[k]}{extra}")
    for note in summary.get("notes", []):
        print(f"note: {note}")
    for warning in summary.get("warnings", []):
        print(f"warning: {warning}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from .errors import ConfigError
    from .loader import check_hierarchy

    failed = False
    for f in args.files:
        try:
            h = check_hierarchy(f, args.overrides)
        except ConfigError as exc:
            failed = True
            for line in str(exc).splitlines():
                print(line, file=sys.stderr)
            continue
        composite = sum(1 for n in h.nodes.values() if n.kind == "composite")
        print(f"{f}: ok ({len(h.nodes)} tasks, {composite} composite, simulator '{h.simulator_name}')")
    return EXIT_USAGE if failed else 0


def cmd_init(args: argparse.Namespace) -> int:
    from .templates import write_template

    for path in write_template(args.template, args.dir, args.name):
        print(f"wrote {path}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """Warnings on stdout as FILE:LINE:COL: warning: ...; exit 1 if any, 0 if none (2: a file that does not load)."""
    from .check import check_file
    from .errors import RunError

    if args.samples < 1:
        raise RunError("--samples must be at least 1")
    warned = False
    for f in args.files:
        report = check_file(f, args.overrides, args.samples, args.seed)
        for finding in report.findings:
            print(finding)
        warned = warned or bool(report.findings)
        if report.findings:
            verdict = f"{len(report.findings)} warning(s)"
        elif report.states:
            verdict = "abstractions ok"
        else:
            verdict = "nothing checked: no state is reached by random choices of primitives without arguments"
        print(f"{f}: {verdict} ({report.coverage})")
    return 1 if warned else 0


def cmd_show(args: argparse.Namespace) -> int:
    from .loader import load_hierarchy
    from .show import to_dot, to_tree

    h = load_hierarchy(args.file)
    print(to_dot(h) if args.dot else to_tree(h))
    return 0


def cmd_plugins(args: argparse.Namespace) -> int:
    from .registry import get_registry

    reg = get_registry()
    from .components import KINDS

    if args.schema:
        print(json.dumps({k: [c.describe() for c in reg.components(k)] for k in KINDS}, indent=2, default=str))
        return 0
    listing = []
    for info in reg.plugins:
        comps = [(c.kind, c.name) for k in KINDS for c in reg.components(k) if c.plugin == info["name"]]
        comps += [("command", c.name) for c in reg.commands.values() if c.plugin == info["name"]]
        listing.append(
            {
                "name": info["name"],
                "distribution": info["distribution"],
                "version": info["version"],
                "hooks": info["hooks"],
                "components": [f"{k}:{n}" for k, n in comps],
            }
        )
    if args.json:
        print(json.dumps(listing, indent=2))
        return 0
    for item in listing:
        print(f"{item['name']} ({item['distribution']} {item['version']})")
        for comp in item["components"]:
            kind, name = comp.split(":", 1)
            doc = reg.commands[name].help if kind == "command" else reg.get(kind, name).doc
            print(f"    {kind:12s} {name:20s} {doc}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from .errors import RunError
    from .replay import replay

    if args.fps < 1:
        raise RunError("--fps must be at least 1")
    done = replay(args.run_dir, args.out, args.episode, args.fps)
    line = done.get("line")
    if line is None:
        line = f"wrote {done['out']}: {done['frames']} frames of a {done['steps']}-step episode, "
        line += f"return {done['return']:.2f}"
    print(line)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from .errors import RunError
    from .job import evaluate_run

    if args.episodes is not None and args.episodes < 1:
        raise RunError("--episodes must be at least 1")
    result = evaluate_run(args.run_dir, args.episodes)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        how = "exact expectation over" if result.get("exact") else "over"
        print(
            f"mean return {result['mean_return']:.4f} ± {result['std_return']:.4f} {how} {result['episodes']} "
            f"{'start states' if result.get('exact') else 'episodes'} ({result['completed']:.6g} completed)"
        )
        if result.get("optimal_return") is not None:
            print(f"optimal return {result['optimal_return']:.4f}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from .errors import RunError
    from .job import load_run_hierarchy
    from .plotting import plot_run, plot_runs
    from .runs import RunFolder

    def is_run(folder: Path) -> bool:
        return (folder / "run.json").is_file() and (folder / "metrics.csv").is_file()

    given = [Path(d) for d in args.run_dir]
    if len(given) == 1 and is_run(given[0]):
        one = RunFolder(given[0])
        for drawn in plot_run(one.root, load_run_hierarchy(one)):
            print(drawn)
        return 0
    runs = []
    for d in given:
        found = [d] if is_run(d) else sorted(c for c in d.iterdir() if c.is_dir() and is_run(c)) if d.is_dir() else []
        if not found:
            raise RunError(f"{d}: no run folder there (a run folder holds run.json and metrics.csv)")
        runs += found
    groups: dict[str, list] = {}
    infos = [RunFolder(run_dir).read_json("run.json") for run_dir in runs]
    sets = [[o for o in info.get("overrides", []) if not o.startswith("training.seed=")] for info in infos]
    shared = set.intersection(*(set(x) for x in sets)) if sets else set()  # the settings every run has: not a label
    for run_dir, info, own in zip(runs, infos, sets):
        differ = [o for o in own if o not in shared]
        label = Path(str(info.get("source", run_dir.name))).stem + (" " + " ".join(differ) if differ else "")
        curve = [
            (int(r["primitive_steps"]), float(r["eval_return"]))
            for r in RunFolder(run_dir).read_metrics()
            if r.get("eval_return") not in ("", None)
        ]
        groups.setdefault(label, []).append(curve)
    overlay = plot_runs(groups, Path(args.out or "runs.png"), f"{len(runs)} runs")
    if overlay is None:
        raise RunError("no evaluations to draw in these runs")
    print(overlay)
    for label, curves in groups.items():
        print(f"  {label}: {len(curves)} run(s)")
    return 0


def cmd_optimize(args: argparse.Namespace) -> int:
    import dataclasses

    import numpy as np
    import yaml

    from . import testfunctions
    from .bayesopt import BOSettings, minimize
    from .errors import RunError, allowed, did_you_mean

    if args.function not in testfunctions.NAMES:
        raise RunError(
            f"unknown test function '{args.function}'{did_you_mean(args.function, testfunctions.NAMES)}; "
            f"{allowed(testfunctions.NAMES)}"
        )
    if args.evals < 1 or args.dim < 1:
        raise RunError("--evals and --dim must be at least 1")
    fields = {f.name for f in dataclasses.fields(BOSettings)}
    given = {}
    for item in args.overrides:
        key, sep, raw = item.partition("=")
        if not sep or key not in fields:
            raise RunError(
                f"--set {item}: expected SETTING=VALUE with a setting of BOSettings"
                f"{did_you_mean(key, fields)}; {allowed(sorted(fields))}"
            )
        value = yaml.safe_load(raw)
        given[key] = tuple(value) if isinstance(value, list) else value
    try:
        settings = BOSettings(**{**given, "max_evals": args.evals})
        settings.check()
    except (TypeError, ValueError) as exc:
        raise RunError(f"--set: {exc}") from None
    try:
        fn = testfunctions.get(args.function, args.dim)
    except ValueError as exc:  # e.g. powell's dimension must be a multiple of 4
        raise RunError(f"--dim {args.dim}: {exc}") from None
    opt = minimize(fn, fn.bounds, settings, seed=args.seed)
    curves = {"ours": np.minimum.accumulate(-opt.values)}
    if args.random:
        rng = np.random.default_rng(args.seed)
        lo, hi = fn.bounds[:, 0], fn.bounds[:, 1]
        curves["random"] = np.minimum.accumulate(
            [float(fn(lo + u * (hi - lo))) for u in rng.random((args.evals, fn.dim))]
        )
    if args.json:
        print(
            json.dumps(
                {
                    "function": fn.name,
                    "f_min": fn.f_min,
                    "seconds": opt.elapsed,
                    "best_x": opt.best_x.tolist(),
                    **{k: v.tolist() for k, v in curves.items()},
                },
                indent=2,
            )
        )
        return 0
    marks = sorted({n for n in (1, 5, 10, 20, 30, 45, 60, 85, 100, 200, 500, 1000) if n <= args.evals} | {args.evals})
    print(f"{fn.name}: minimum {fn.f_min:.6g}; best value found after n evaluations")
    print(f"  {'n':>5s}  " + "  ".join(f"{k:>12s}" for k in curves))
    for n in marks:
        print(f"  {n:5d}  " + "  ".join(f"{c[n - 1]:12.6g}" for c in curves.values()))
    print(f"  {opt.elapsed:.1f} s; best x = [{', '.join(f'{v:.4g}' for v in opt.best_x)}]")
    return 0


def cmd_experiment(args: argparse.Namespace) -> int:
    from .components import check_value
    from .errors import RunError
    from .registry import get_registry

    reg = get_registry()
    if not args.name:
        for comp in reg.components("experiment"):
            print(f"{comp.name:16s} {comp.doc}")
        return 0
    found = reg.find("experiment", args.name)
    if found is None:
        from .errors import allowed, did_you_mean

        raise RunError(
            f"unknown experiment '{args.name}'{did_you_mean(args.name, reg.names('experiment'))}; "
            f"{allowed(reg.names('experiment'))}"
        )
    comp = found
    given = {
        "seeds": args.seeds,
        "sim": args.sim,
        "methods": args.methods,
        "quick": args.quick or None,
        "map": args.map,
        "hours": args.hours,
    }
    settings = {}
    for name, value in given.items():
        if value is None:
            continue
        param = comp.param(name)
        if param is None:
            raise RunError(f"experiment '{args.name}' has no --{name} option")
        problem = "must be at least 1" if name == "seeds" and value < 1 else check_value(param, value)
        if problem:
            raise RunError(f"--{name} {problem}")
        settings[name] = value
    run_overrides = []
    for item in args.overrides:
        # An undotted key names one of the experiment's own settings (docs/reference.md lists them); a dotted
        # one overrides every run's hierarchy.
        key, sep, _ = item.partition("=")
        if not sep or "." in key:
            run_overrides.append(item)
            continue
        from .loader import parse_override

        param, value = comp.param(key.strip()), parse_override(item)[1]
        if param is None:
            from .errors import did_you_mean

            own = [p.name for p in comp.params]
            raise RunError(
                f"--set {item}: experiment '{args.name}' has no setting '{key.strip()}'"
                f"{did_you_mean(key.strip(), own)}; its settings: {', '.join(own) or 'none'}"
                " (a dotted KEY overrides every run's hierarchy, e.g. training.seed=3)"
            )
        problem = check_value(param, value)
        if problem:
            raise RunError(f"--set {item}: {key.strip()} {problem}")
        if settings.get(key.strip(), value) != value:
            raise RunError(f"--set {item}: --{key.strip()} says {settings[key.strip()]!r}; give it once")
        settings[key.strip()] = value
    out_dir = Path(args.results_dir) / args.name
    existed = out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    from .parallel import use_executor

    use_executor(args.executor, args.address)
    from .experiment import use_overrides

    use_overrides(run_overrides)
    try:
        summary = comp.factory(out_dir, args.jobs, **settings)
    except HrlkitError:
        if not existed and out_dir.is_dir() and not any(out_dir.iterdir()):
            out_dir.rmdir()  # refused before it wrote anything: leave no empty folder behind
        raise
    print(json.dumps(summary.get("table", summary), indent=2, default=str))
    print(f"results: {out_dir}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .errors import RunError
    from .parallel import use_executor
    from .sweep import run_sweep

    if args.seeds < 1:
        raise RunError("--seeds must be at least 1")
    use_executor(args.executor, args.address)
    out_dir = Path(args.results_dir) / (args.name or f"sweep-{Path(args.file).stem}")
    summary = run_sweep(args.file, args.grid, args.overrides, args.seeds, out_dir, args.jobs)
    for point in summary["points"]:
        ev, st = point["final_eval_return"], point["steps_to_optimal"]
        reached = f"{st['n_reached']}/{st['n']} reached the optimum" + (
            f" (median {st['median']:.0f} steps)" if st.get("median") is not None else ""
        )
        print(f"{' '.join(point['set']):50s} final eval {ev.get('mean', float('nan')):9.3f}  {reached}")
    print(f"results: {out_dir}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
