"""A fleet's run folder (``hrlkit fleet --run-dir``): what was learned, and ``hrlkit replay`` of it.

The folder is an hrlkit run folder made by :func:`hrlkit.job.open_command_folder`
(run.json with ``command: fleet``, config.yaml and the files it reads), and holds

* ``evaluations.csv`` — one row per evaluation, written as it is made;
* ``policy.pkl`` — every taxi's learners (a shared learner once), rewritten
  after each evaluation, so a run that is stopped keeps its last policy;
* ``summary.json`` — the oracle's figures and the last evaluation.

``hrlkit replay DIR --out F.gif`` draws the greedy fleet on the passenger
stream its evaluations used (``--episode K``: the K-th stream from there).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from hrlkit.errors import CheckpointError
from hrlkit.job import load_policy_into, load_run_hierarchy, open_command_folder, policy_payload
from hrlkit.runs import RunFolder, atomic_write_bytes, atomic_write_text, pack, unpack

from .fleet import Fleet, FleetSettings

COLUMNS = (
    "fleet_hours",
    "deliveries_per_hour",
    "of_oracle",
    "mean_wait_s",
    "abandoned",
    "passengers",
    "delivered",
    "hours_waited_at_intersections",
)
POLICY = "policy.pkl"
FORMAT = "hrlkit-fleet-policy"
#: City hours a replay draws.
REPLAY_HOURS = 0.1


class FleetFolder:
    """The run folder of one ``hrlkit fleet`` run, written as it learns."""

    def __init__(self, run_dir: str | Path, fleet: Fleet, file: Any, overrides: list[str], force: bool, **info: Any):
        s = fleet.settings
        self.fleet = fleet
        self.folder = open_command_folder(
            run_dir,
            "fleet",
            fleet.hierarchies[0],
            str(file),
            overrides,
            force,
            fleet={"taxis": s.taxis, "share": s.share, "load": s.load, "seed": fleet.seed, **info},
        )
        self.rows: list[dict[str, Any]] = []

    @property
    def root(self) -> Path:
        return self.folder.root

    def evaluated(self, row: dict[str, Any], oracle: dict[str, Any]) -> None:
        """One evaluation: its row, the policy as it is now, and the summary so far."""
        self.rows.append({c: row.get(c) for c in COLUMNS})
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(COLUMNS)
        writer.writerows([[r[c] for c in COLUMNS] for r in self.rows])
        atomic_write_text(self.root / "evaluations.csv", buf.getvalue())
        self.folder.write_json("summary.json", {"oracle": oracle, "last": self.rows[-1], "evaluations": len(self.rows)})
        save_policy(self.folder, self.fleet)

    def close(self) -> None:
        self.folder.close()


def save_policy(folder: RunFolder, fleet: Fleet) -> None:
    """Every hierarchy's learners, a shared learner only in the first."""
    first, shared = fleet.hierarchies[0], set(fleet.shared_tasks)
    policies = [policy_payload(first)]
    policies += [policy_payload(h, tasks=set(h.nodes) - shared) for h in fleet.hierarchies[1:]]
    atomic_write_bytes(folder.root / POLICY, pack({"format": FORMAT, "version": 1, "policies": policies}))


def load_fleet(run_dir: str | Path) -> tuple[Fleet, dict[str, Any]]:
    """The fleet of a run folder, its learners as they were saved; and run.json's ``fleet`` entry."""
    folder = RunFolder(Path(run_dir))
    load_run_hierarchy(folder, "fleet")  # the stored files and the fingerprint: refused if edited since
    info = folder.read_json("run.json").get("fleet")
    if not isinstance(info, dict) or not {"taxis", "share", "load", "seed"} <= set(info):
        raise CheckpointError(f"{folder.root / 'run.json'}: error: its 'fleet' entry (taxis, share, load, seed) is "
                              "missing or damaged")  # fmt: skip
    where = folder.root / POLICY
    if not where.is_file():
        raise CheckpointError(f"{where}: error: the fleet's policy is missing (the run stopped before it evaluated)")
    payload = unpack(where)
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{where}: error: not an hrlkit fleet policy file")
    settings = FleetSettings(taxis=int(info["taxis"]), share=str(info["share"]), load=float(info["load"]))
    fleet = Fleet(folder.root / "config.yaml", [], settings, seed=int(info["seed"]))
    policies = payload.get("policies")
    if not isinstance(policies, list) or len(policies) != len(fleet.hierarchies):
        fleet.close()
        raise CheckpointError(f"{where}: error: it holds no policy for each of the fleet's {len(fleet.hierarchies)}")
    for h, policy in zip(fleet.hierarchies, policies):
        load_policy_into(h, policy, str(where))
    return fleet, info


def replay(run_dir: Any, out: Any, episode: int, fps: int) -> dict[str, Any]:
    """``hrlkit replay`` of a fleet's folder: the greedy fleet for 0.1 city hours on its K-th stream."""
    fleet, info = load_fleet(run_dir)
    try:
        stream = int(info.get("stream", 1000 + fleet.seed)) + episode - 1
        drawn = fleet.animate(out, REPLAY_HOURS, stream, fps=fps)
    finally:
        fleet.close()
    line = (
        f"wrote {out}: {drawn['frames']} frames of {fleet.settings.taxis} taxis for {REPLAY_HOURS:g} city hours, "
        f"{drawn['delivered']} delivered"
    )
    return {"out": str(out), "frames": drawn["frames"], "line": line, "delivered": drawn["delivered"]}
