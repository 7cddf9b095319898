"""Nothing on disk is lost: --force replaces only run folders, one process at a time holds a run, a failed start
leaves nothing behind and a run killed before its first checkpoint can be resumed (issue 13, items 1, 2, 7)."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import HIERARCHIES
from hrlkit.runs import pack

TAXI = HIERARCHIES / "taxi5x5_flat.yaml"
TINY = ["--set", "training.episodes=30", "--set", "training.eval_every_steps=0", "--quiet"]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _episodes(metrics: Path) -> list[int]:
    with open(metrics, newline="") as fh:
        return [int(row["episode"]) for row in csv.DictReader(fh)]


def test_force_refuses_a_folder_that_is_not_a_run(cli, tmp_path):
    notes = tmp_path / "notes"
    (notes / "drafts").mkdir(parents=True)
    (notes / "todo.txt").write_text("buy milk\n")
    (notes / "drafts" / "idea.md").write_bytes(b"\x00binary\xff")
    before = _snapshot(notes)
    res = cli("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "notes", "--force", *TINY)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.count("\n") == 1 and "is not an hrlkit run" in res.stderr and "notes" in res.stderr
    assert _snapshot(notes) == before  # every file as it was
    # A run of hrlkit 0.1.0 (no marker yet, but the run.json it wrote) counts as a run.
    old = tmp_path / "old"
    old.mkdir()
    (old / "run.json").write_text('{"source": "x.yaml", "overrides": [], "run_id": "old", "hrlkit": "0.1.0"}\n')
    res = cli("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "old", "--force", *TINY)
    assert res.returncode == 0, res.stderr
    # A run folder (it has the marker) is replaced by --force.
    assert cli("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "run", *TINY).returncode == 0
    (tmp_path / "run" / "mine.txt").write_text("left by the user in a run folder\n")
    res = cli("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "run", "--force", *TINY)
    assert res.returncode == 0, res.stderr
    assert not (tmp_path / "run" / "mine.txt").exists() and _episodes(tmp_path / "run" / "metrics.csv") == list(
        range(1, 31)
    )


def test_a_refused_start_leaves_nothing_behind(cli, tmp_path):
    res = cli("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "ghost", "--resume", *TINY)
    assert res.returncode == 2 and "does not exist" in res.stderr
    assert not (tmp_path / "ghost").exists()
    # A file that does not validate creates no folder either.
    res = cli("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "bad", "--set", "training.seed=x", *TINY)
    assert res.returncode == 2 and not (tmp_path / "bad").exists()


def test_a_run_killed_before_its_first_checkpoint_resumes_from_the_start(cli, tmp_path):
    args = ("run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "r", *TINY)
    assert cli(*args).returncode == 0
    run = tmp_path / "r"
    reference = _episodes(run / "metrics.csv")
    # What a kill before the first checkpoint leaves: the marker, run.json, config.yaml, a header-only metrics.csv.
    for name in ("checkpoint.ckpt", "policy.pkl", "summary.json"):
        (run / name).unlink()
    header = (run / "metrics.csv").read_text().splitlines()[0] + "\n"
    (run / "metrics.csv").write_text(header)
    res = cli(*args)
    assert res.returncode == 2 and "--resume" in res.stderr and "--force" in res.stderr
    res = cli(*args, "--resume")
    assert res.returncode == 0, res.stderr
    assert "note: run 'r' stopped before its first checkpoint: it starts from the beginning" in res.stderr
    assert _episodes(run / "metrics.csv") == reference


RACER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from hrlkit.errors import HrlkitError
    from hrlkit.job import train_run
    from hrlkit.loader import load_hierarchy

    taxi, results, me, reps = sys.argv[1], Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    sets = ["training.episodes=40", "training.eval_every_steps=0"]
    for rep in range(reps):
        h = load_hierarchy(taxi, sets)               # ready to train before the race starts
        (results / f"ready-{rep}-{me}").touch()
        while not (results / f"go-{rep}").exists():
            time.sleep(0.0005)
        try:                                         # what `hrlkit run` does, less the plots
            train_run(taxi, sets, results_dir=results, run_id=f"race{rep}", plots=False, hierarchy=h)
            rc = 0
        except HrlkitError as exc:
            rc = exc.exit_status
            (results / f"why-{rep}-{me}").write_text(str(exc))
        (results / f"rc-{rep}-{me}").write_text(str(rc))
    """
)


def test_processes_that_start_the_same_run_at_once_train_it_once(tmp_path):
    procs, reps = 4, 20
    script = tmp_path / "racer.py"
    script.write_text(RACER)
    results = tmp_path / "runs"
    results.mkdir()
    racers = [
        subprocess.Popen(
            [sys.executable, str(script), str(TAXI), str(results), str(i), str(reps)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(procs)
    ]
    try:
        for rep in range(reps):
            deadline = time.monotonic() + 120
            while sum((results / f"ready-{rep}-{i}").exists() for i in range(procs)) < procs:
                assert time.monotonic() < deadline, "the racers did not get ready"
                time.sleep(0.001)
            (results / f"go-{rep}").touch()  # all four start this run now
        for p in racers:
            _, err = p.communicate(timeout=300)
            assert p.returncode == 0, err
    finally:
        for p in racers:
            p.kill()
    for rep in range(reps):
        codes = sorted(int((results / f"rc-{rep}-{i}").read_text()) for i in range(procs))
        assert codes == [0, 2, 2, 2], (rep, codes)
        assert _episodes(results / f"race{rep}" / "metrics.csv") == list(range(1, 41)), rep
        summary = json.loads((results / f"race{rep}" / "summary.json").read_text())
        assert summary["episodes"] == 40
    refusals = [p.read_text() for p in results.glob("why-*")]
    assert len(refusals) == 3 * reps
    # The losers met the lock while the winner trained (a late one finds a finished run: refused too).
    assert sum("is in use by another hrlkit process" in r for r in refusals) >= reps


# -- damaged run folders (item 6): refused with one line, nothing on disk changed -----------------------------


def _trained(cli, results: Path, run_id: str, *extra: str) -> Path:
    res = cli("run", str(TAXI), "--results-dir", str(results), "--run-id", run_id, *TINY, *extra)
    assert res.returncode == 0, res.stderr
    return results / run_id


def _refused(res, *pieces: str) -> None:
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.count("\n") == 1, res.stderr
    for piece in pieces:
        assert piece in res.stderr, res.stderr


class _Result:
    """What `hrlkit ARGS` gave, run in this process (no interpreter to start: fast enough for many cases)."""

    def __init__(self, capsys, *args: str):
        from hrlkit.cli import main

        self.returncode = main(list(args))
        captured = capsys.readouterr()
        self.stdout, self.stderr = captured.out, captured.err


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    from conftest import hrlkit_cli

    base = tmp_path_factory.mktemp("two")
    a = _trained(hrlkit_cli, base, "a")
    b = _trained(hrlkit_cli, base, "b", "--set", "training.seed=7", "--set", "defaults.params.alpha=0.3")
    return a, b


def _copy(run: Path, to: Path) -> Path:
    shutil.copytree(run, to)
    return to


DAMAGE = {
    "checkpoint of another hierarchy": (
        lambda a, b: shutil.copy(b / "checkpoint.ckpt", a / "checkpoint.ckpt"),
        "resume",
        ["checkpoint.ckpt: error: the checkpoint is from another hierarchy"],
    ),
    "checkpoint that is no trainer state": (
        lambda a, b: (a / "checkpoint.ckpt").write_bytes(pack({"hello": "world"})),
        "resume",
        ["checkpoint.ckpt: error: the file holds no trainer state"],
    ),
    "checkpoint cut short": (
        lambda a, b: (a / "checkpoint.ckpt").write_bytes((a / "checkpoint.ckpt").read_bytes()[:-7]),
        "resume",
        ["checkpoint is corrupt or truncated"],
    ),
    "metrics.csv deleted": (
        lambda a, b: (a / "metrics.csv").unlink(),
        "resume",
        ["metrics.csv is missing"],
    ),
    "metrics.csv binary": (
        lambda a, b: (a / "metrics.csv").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe"),
        "resume",
        ["metrics.csv is damaged"],
    ),
    "metrics.csv without its header": (
        lambda a, b: (a / "metrics.csv").write_text("1,2,3\n"),
        "resume",
        ["metrics.csv:1:1: error: metrics.csv does not start with its header"],
    ),
    "policy of another hierarchy": (
        lambda a, b: shutil.copy(b / "policy.pkl", a / "policy.pkl"),
        "evaluate",
        ["policy.pkl: error: the policy was learned for another hierarchy"],
    ),
    "policy that is a checkpoint": (
        lambda a, b: shutil.copy(a / "checkpoint.ckpt", a / "policy.pkl"),
        "evaluate",
        ["policy.pkl: error: not an hrlkit policy file"],
    ),
    "run.json without its source": (
        lambda a, b: (a / "run.json").write_text('{"run_id": "a"}\n'),
        "evaluate",
        ["run.json: error: run.json does not say which hierarchy file was trained"],
    ),
    "run.json that is not JSON": (
        lambda a, b: (a / "run.json").write_text("{source: x\n"),
        "evaluate",
        ["run.json:1:2: invalid JSON"],
    ),
}


@pytest.mark.parametrize("damage", list(DAMAGE), ids=list(DAMAGE))
def test_a_damaged_run_folder_is_refused_and_left_as_it_is(capsys, tmp_path, two_runs, damage):
    harm, command, pieces = DAMAGE[damage]
    a = _copy(two_runs[0], tmp_path / "a")
    harm(a, two_runs[1])
    before = _snapshot(a)
    if command == "resume":
        res = _Result(capsys, "run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "a", "--resume", *TINY)
    else:
        res = _Result(capsys, "evaluate", str(a))
    _refused(res, *pieces)
    assert _snapshot(a) == before


def test_a_run_folder_needs_nothing_outside_it_and_refuses_its_own_config_edited(capsys, tmp_path):
    source = tmp_path / "src" / "taxi.yaml"
    source.parent.mkdir()
    source.write_text(TAXI.read_text())
    res = _Result(capsys, "run", str(source), "--results-dir", str(tmp_path), "--run-id", "r", *TINY)
    assert res.returncode == 0, res.stderr
    first = _Result(capsys, "evaluate", str(tmp_path / "r"))
    assert first.returncode == 0, first.stderr
    # The source is provenance only: edited, then moved away, the run evaluates as it did.
    source.write_text(TAXI.read_text().replace("alpha: 0.1", "alpha: 0.25"))
    source.rename(tmp_path / "elsewhere.yaml")
    again = _Result(capsys, "evaluate", str(tmp_path / "r"))
    assert (again.returncode, again.stdout) == (0, first.stdout)
    config = (tmp_path / "r" / "config.yaml").read_text()
    assert "unseen: initial" in config and "eval_seed: 12345" in config  # every default, resolved
    # The run's own config.yaml is what it was trained on: an edit there is refused, the folder untouched.
    (tmp_path / "r" / "config.yaml").write_text(config.replace("alpha: 0.1", "alpha: 0.25"))
    before = _snapshot(tmp_path / "r")
    _refused(_Result(capsys, "evaluate", str(tmp_path / "r")), "config.yaml has been edited since run 'r' was trained")
    assert _snapshot(tmp_path / "r") == before


def test_a_run_keeps_the_files_it_reads_by_content(capsys, tmp_path):
    from hrlkit.plugins.city import write_city

    write_city(
        tmp_path / "city.yaml", blocks=(2, 2), block_length=(100.0, 100.0), oneway_fraction=0.0, stands=3, seed=0
    )
    hop = HIERARCHIES / "vancouver_hop.yaml"
    args = ["--set", f"simulator.params.map_file={tmp_path / 'city.yaml'}", "--set", "tasks.Navigate.learner=maxq_q"]
    res = _Result(capsys, "run", str(hop), "--results-dir", str(tmp_path), "--run-id", "h", *TINY, *args)
    assert res.returncode == 0, res.stderr
    run = tmp_path / "h"
    info = json.loads((run / "run.json").read_text())
    (kept,) = info["files"]
    assert kept.startswith("files/city-") and f"map_file: {kept}" in (run / "config.yaml").read_text()
    assert (run / kept).read_bytes() == (tmp_path / "city.yaml").read_bytes()
    assert info["environment"]["libraries"]["numpy"] and info["environment"]["python"]
    first = _Result(capsys, "evaluate", str(run))
    (tmp_path / "city.yaml").unlink()  # the map it was trained on is gone: the run does not need it
    again = _Result(capsys, "evaluate", str(run))
    assert (again.returncode, again.stdout) == (0, first.stdout)
    (run / kept).write_text((run / kept).read_text().replace("100.0", "101.0", 1))
    _refused(_Result(capsys, "evaluate", str(run)), "the file has changed since the run was trained with it")


def test_resume_may_raise_the_budget_and_nothing_else(capsys, tmp_path):
    res = _Result(capsys, "run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "b", *TINY)
    assert res.returncode == 0, res.stderr
    run = tmp_path / "b"
    assert _episodes(run / "metrics.csv")[-1] == 30
    more = _Result(capsys, "run", str(run), "--resume", "--quiet", "--set", "training.episodes=45")
    assert more.returncode == 0, more.stderr
    assert _episodes(run / "metrics.csv") == list(range(1, 46))
    assert "episodes: 45" in (run / "config.yaml").read_text()
    before = _snapshot(run)
    changed = _Result(capsys, "run", str(run), "--resume", "--quiet", "--set", "training.eval_seed=7")
    _refused(changed, "differs from the run's config.yaml in more than its budget")
    assert _snapshot(run) == before
