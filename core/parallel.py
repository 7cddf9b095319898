"""Run independent jobs (seeds, configurations) in local processes or on a Ray cluster.

``run_parallel(fn, jobs, workers)`` calls ``fn(**kwargs)`` for each kwargs
dict in ``jobs`` and returns the results in the same order. ``fn`` must be
a module-level function (it is pickled). With ``workers <= 1`` everything
runs in this process, which is what tests and debuggers want.

Where the jobs run is the *executor*:

* ``local`` (the default): a pool of spawned processes on this machine;
* ``ray``: Ray tasks, on the cluster at ``address`` (``ray.init(address=...)``;
  ``auto`` finds a running one, ``ray://host:10001`` is a Ray client) or, with
  no address, on a Ray instance started here for the duration of the call.
  Every node of a cluster needs the same hrlkit (and plugins) installed.

Each job seeds everything it draws from its own arguments, so both executors
return the same results for the same jobs. ``use_executor`` sets the
executor for every later ``run_parallel`` call that does not name one; the
CLI calls it for ``--executor`` / ``--address``, so experiments need not
pass it along.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from .errors import HrlkitError, RunError, allowed, did_you_mean

EXECUTORS = ("local", "ray")

_chosen: dict[str, Any] = {"executor": "local", "address": None}


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


def use_executor(executor: str = "local", address: str | None = None) -> None:
    """Make ``executor`` (and the Ray ``address``) the default of later ``run_parallel`` calls."""
    _chosen["executor"], _chosen["address"] = _check(executor, address)


def current_executor() -> tuple[str, str | None]:
    return _chosen["executor"], _chosen["address"]


def _check(executor: str, address: str | None) -> tuple[str, str | None]:
    if executor not in EXECUTORS:
        raise RunError(f"unknown executor '{executor}'{did_you_mean(executor, EXECUTORS)}; {allowed(EXECUTORS)}")
    if address is not None and executor != "ray":
        raise RunError("--address is the address of a Ray cluster: use it with --executor ray")
    return executor, address


def run_parallel(
    fn: Callable[..., Any],
    jobs: Sequence[dict],
    workers: int | None = None,
    executor: str | None = None,
    address: str | None = None,
) -> list[Any]:
    if executor is None:
        executor, address = current_executor()
    elif address is None and executor == _chosen["executor"]:
        address = _chosen["address"]
    executor, address = _check(executor, address)
    if executor == "ray":
        return _run_ray(fn, list(jobs), workers, address)
    workers = default_workers() if workers is None else workers
    if workers <= 1 or len(jobs) <= 1:
        return [fn(**kw) for kw in jobs]
    # spawn: a fresh interpreter per worker, so no physics client or RNG is shared across fork.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
        futures = [pool.submit(fn, **kw) for kw in jobs]
        return [f.result() for f in futures]


# -- Ray ---------------------------------------------------------------------------


def _call(fn: Callable[..., Any], kwargs: dict) -> Any:
    return fn(**kwargs)


def _run_ray(fn: Callable[..., Any], jobs: list[dict], workers: int | None, address: str | None) -> list[Any]:
    try:
        import ray
    except ImportError:
        raise RunError("--executor ray needs Ray: pip install 'hrlkit[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.WARNING}
        if address is None:
            options["num_cpus"] = workers if workers and workers > 0 else default_workers()
        try:
            ray.init(address=address, **options)
        except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
            where = f"the Ray cluster at '{address}'" if address else "a local Ray instance"
            raise RunError(f"cannot start or reach {where}: {str(exc).splitlines()[0] if str(exc) else exc}") from None
    try:
        task = ray.remote(_call)
        # At most `workers` jobs in flight when asked (a shared cluster); else as many as Ray schedules.
        limit = workers if workers and workers > 0 else len(jobs)
        refs: list = []
        pending: list = []
        for kw in jobs:
            if len(pending) >= limit:
                _, pending = ray.wait(pending, num_returns=1)
            ref = task.remote(fn, kw)
            refs.append(ref)
            pending.append(ref)
        try:
            return ray.get(refs)
        except ray.exceptions.RayTaskError as exc:
            # The job's own exception, as a local run would raise it (a user error stays one line).
            cause = getattr(exc, "cause", None)
            if isinstance(cause, HrlkitError):
                raise cause from None
            if isinstance(cause, Exception):
                raise cause from exc  # a bug in the job: its traceback stays attached
            raise
    finally:
        if started_here:
            ray.shutdown()


def single_threaded_blas(fn: Callable[[], Any]) -> Any:
    """Run fn() with one BLAS thread in every worker it starts (unless the environment says
    otherwise), so that seeds run in parallel processes do not oversubscribe the cores."""
    keys = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in keys}
    for k in keys:
        os.environ.setdefault(k, "1")
    try:
        return fn()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
