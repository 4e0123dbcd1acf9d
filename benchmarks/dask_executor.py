"""The Dask executor: the case matrix runs as tasks on a Dask distributed cluster.

``--executor dask --scheduler ADDRESS`` uses a running cluster; ``--executor
dask-local`` starts a ``LocalCluster`` of ``--jobs`` single-threaded worker processes.
A case runs inside a worker process, which keeps built solvers across the cases it
is given (as the local workers do). Rows come back to this process, which alone
writes the run directory, so a cluster needs no shared file system.

A case over its time limit ends its worker process: a watchdog thread in the task
records the case on the scheduler's event log and exits the process; the row says
``timeout``. A worker process that dies otherwise gives a ``crashed`` row. A local
cluster is configured so that a task is never retried on another worker
(``allowed-failures`` 0), and each worker has one case at a time (see :func:`run_dask`),
so a death costs one row. A remote scheduler
keeps its own settings: with Dask's default of 3 retries, a case that kills its
worker is tried on 4 workers before its row says ``crashed``. The local cluster's
workers ignore SIGINT, which a Ctrl-C sends them too: the run stops the cluster itself.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import threading
import time
from pathlib import Path
from typing import Callable

from distributed.diagnostics.plugin import WorkerPlugin

from ocsuite.benchmarks.records import Case, Row
from ocsuite.benchmarks.runner import CaseQueue, RunStats, c_output_to
from ocsuite.benchmarks.store import Instances, RunStore
from ocsuite.problems.instances import Instance


TIMEOUT_TOPIC = "ocsuite-timeout"
LOCAL_CLUSTER_CONFIG = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.worker.daemon": False,
    # the workers' statistical profiler and GIL monitor sample from threads beside the task:
    # they take the GIL and CPU time from the solves being timed
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
}
_worker_cache = None


def _timed_out(worker, case_id: str, timeout_s: float) -> None:
    """Watchdog: report the case to the scheduler, give the message time to leave, exit."""
    with contextlib.suppress(Exception):
        worker.log_event(TIMEOUT_TOPIC, {"case_id": case_id, "timeout_s": timeout_s})
    time.sleep(1.0)
    os._exit(124)


def run_case_task(case: Case, instance: Instance, plugins: list[str], output_path: str | None) -> Row:
    """One case on a Dask worker (the task function; importable there)."""
    global _worker_cache
    from distributed import get_worker

    from ocsuite import solvers
    from ocsuite.benchmarks.worker import Cache, run_case

    if _worker_cache is None:
        solvers.load_plugins(plugins)
        _worker_cache = Cache()
    watchdog = threading.Timer(case.timeout_s, _timed_out, args=(get_worker(), case.case_id, case.timeout_s))
    watchdog.daemon = True
    watchdog.start()
    try:
        # solver libraries print from C; on a worker that sees the run directory it goes to the log
        redirect = output_path and Path(output_path).parent.is_dir()
        with c_output_to(output_path) if redirect else contextlib.nullcontext():
            return run_case(case, instance, _worker_cache)
    finally:
        watchdog.cancel()


class _IgnoreSigint(WorkerPlugin):
    """A worker plugin (run in the worker's main thread): SIGINT is the run's alone."""

    name = "ocsuite-ignore-sigint"

    def setup(self, worker) -> None:  # noqa: ARG002 (the plugin interface)
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def connect(scheduler: str | None, jobs: int):
    """A client of the cluster at ``scheduler``, or of a new local cluster of ``jobs`` workers."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler, timeout="10s") as client:
            yield client
        return
    # the scheduler runs in this process; what it logs of dead workers is in the rows already
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        with LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            client.register_plugin(_IgnoreSigint())
            yield client


def worker_count(client) -> int:
    return len(worker_addresses(client))


def run_dask(cases: list[Case], store: RunStore, instances: Instances, client, plugins: list[str] | None = None,
             progress: Callable[[Row], None] | None = None, worker_wait_s: float = 120.0) -> RunStats:
    """Run ``cases`` as tasks on ``client``'s cluster, appending each row to ``store``.

    As the local executor does, each worker runs whole solver groups in plan order
    (:class:`benchmarks.runner.CaseQueue`), one case in flight per worker: the next case
    of a worker's group is sent to that worker when its previous case is back. So a
    worker that dies takes only its own case with it, and every built solver sees the
    same sequence of solves as in a local run.
    """
    from distributed import wait

    stats = RunStats()
    output = str(store.dir / "solver-output.log")
    plugins = list(plugins or [])
    queue = CaseQueue(cases)
    groups: dict[str, tuple | None] = {}  # worker address -> the group it holds
    running: dict = {}  # future -> (worker address, case)
    count = 0
    waiting_since = None

    while queue or running:
        busy = {address for address, _ in running.values()}
        for address in worker_addresses(client):
            groups.setdefault(address, None)
            if address in busy or not queue:
                continue
            held = {key for other, key in groups.items() if other != address}
            case = queue.take(groups[address], held)
            if case is None:
                continue
            groups[address] = case.group
            future = client.submit(run_case_task, case, instances.of(case), plugins, output,
                                   key=f"ocsuite-case-{count}", pure=False,
                                   workers=[address], allow_other_workers=True)
            count += 1
            running[future] = (address, case)
        if not running:  # no worker to take the rest (they died and are not back yet)
            waiting_since = waiting_since or time.monotonic()
            if time.monotonic() - waiting_since > worker_wait_s:
                raise RuntimeError(f"no Dask worker available for {worker_wait_s:g} s")
            time.sleep(0.2)
            continue
        waiting_since = None
        with contextlib.suppress(TimeoutError, asyncio.TimeoutError):  # distinct before Python 3.11
            wait(list(running), timeout=1.0, return_when="FIRST_COMPLETED")
        for future in [f for f in running if f.done()]:
            address, case = running.pop(future)
            try:
                row = future.result()
            except Exception as err:  # the worker died (KilledWorker) or the task could not run
                row = _failed_row(client, case, err)
                groups.pop(address, None)  # a restarted worker comes back under a new address
            future.release()
            stats.record(row, store, progress)
    return stats


def worker_addresses(client) -> list[str]:
    return sorted(client.scheduler_info().get("workers", {}))


def _failed_row(client, case: Case, err: Exception) -> Row:
    row = Row.for_case(case)
    timed_out = False
    for _ in range(20):  # the watchdog's event may trail the worker's death by a moment
        events = client.get_events(TIMEOUT_TOPIC)
        if any(msg.get("case_id") == case.case_id for _, msg in events):
            timed_out = True
            break
        if type(err).__name__ != "KilledWorker":
            break
        time.sleep(0.1)
    if timed_out:
        row.status, row.message = "timeout", f"no answer within {case.timeout_s:g} s; Dask worker ended"
    else:
        text = f"{type(err).__name__}: {err}".splitlines()[0][:300]
        row.status, row.message = "crashed", f"Dask worker died or the task failed ({text})"
    row.finish(0.0)
    return row
