"""Nothing on disk is lost: --force replaces only run folders, one process at a time holds a run, a failed start
leaves nothing behind and a run killed before its first checkpoint can be resumed (issue 13, items 1, 2, 7)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from conftest import HIERARCHIES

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
    sets = ["training.episodes=100", "training.eval_every_steps=0"]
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
        assert _episodes(results / f"race{rep}" / "metrics.csv") == list(range(1, 101)), rep
        summary = json.loads((results / f"race{rep}" / "summary.json").read_text())
        assert summary["episodes"] == 100
    refusals = [p.read_text() for p in results.glob("why-*")]
    assert len(refusals) == 3 * reps
    # The losers met the lock while the winner trained (a late one finds a finished run: refused too).
    assert sum("is in use by another hrlkit process" in r for r in refusals) >= reps
