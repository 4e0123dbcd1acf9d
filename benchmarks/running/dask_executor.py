"""The Dask executor: the case matrix runs as tasks on a Dask distributed cluster.

``--executor dask --scheduler ADDRESS`` uses a running cluster; ``--executor
dask-local`` starts a ``LocalCluster`` of ``--jobs`` single-threaded worker processes.
A case runs inside a worker process, which keeps built solvers across the cases it
is given (as the local workers do). Rows come back to this process, which alone
writes the run directory, so a cluster needs no shared file system.

A task is the repeats of one case (``Case.batch``), timed back to back as on a local
worker. A repeat's step (its solve, the first's with the build and warm-up; its
verification) over the time limit ends its worker process: a watchdog thread in the
task records that repeat on the scheduler's event log and exits the process; its row
says ``timeout``. A worker process that dies otherwise gives a ``crashed`` row, charged
to the first repeat of the task (what the process was doing is lost with it). Either
way the task's other repeats go back to the front of the queue. A local
cluster is configured so that a task is never retried on another worker
(``allowed-failures`` 0), and each worker has one task at a time (see :func:`run_dask`),
so a death costs one row. A remote scheduler
keeps its own settings: with Dask's default of 3 retries, a task that kills its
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

from ocsuite.benchmarks.running.records import Case, Row
from ocsuite.benchmarks.running.runner import CaseQueue, RunStats, c_output_to
from ocsuite.benchmarks.running.store import Instances, RunStore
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


class _Watchdog(threading.Thread):
    """Ends the worker process when a repeat's step runs past the time limit, after
    reporting that repeat to the scheduler (and giving the message time to leave)."""

    def __init__(self, worker, cases: list[Case]):
        super().__init__(daemon=True)
        self.worker, self.cases = worker, cases
        self.index, self.since = 0, time.monotonic()
        self.done = threading.Event()

    def mark(self, index: int) -> None:
        self.index, self.since = index, time.monotonic()

    def run(self) -> None:
        timeout_s = self.cases[0].timeout_s
        while not self.done.wait(max(0.0, self.since + timeout_s - time.monotonic())):
            if time.monotonic() >= self.since + timeout_s:
                with contextlib.suppress(Exception):
                    self.worker.log_event(TIMEOUT_TOPIC, {"case_id": self.cases[self.index].case_id, "timeout_s": timeout_s})
                time.sleep(1.0)
                os._exit(124)


def run_repeats_task(cases: list[Case], instance: Instance, plugins: list[str], output_path: str | None) -> list[Row]:
    """The repeats of one case on a Dask worker (the task function; importable there)."""
    global _worker_cache
    from distributed import get_worker

    from ocsuite import registry
    from ocsuite.benchmarks.running.worker import Cache, run_repeats

    if _worker_cache is None:
        registry.load_plugins(plugins)
        _worker_cache = Cache()
    watchdog = _Watchdog(get_worker(), cases)
    watchdog.start()
    try:
        # solver libraries print from C; on a worker that sees the run directory it goes to the log
        redirect = output_path and Path(output_path).parent.is_dir()
        with c_output_to(output_path) if redirect else contextlib.nullcontext():
            return run_repeats(cases, instance, _worker_cache, watchdog.mark)
    finally:
        watchdog.done.set()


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
    (:class:`benchmarks.runner.CaseQueue`), one task (the repeats of a case) in flight per
    worker: the next task of a worker's group is sent to that worker when its previous one
    is back. So a worker that dies takes only its own task with it, and every built solver
    sees the same sequence of solves as in a local run.
    """
    from distributed import wait

    stats = RunStats()
    output = str(store.dir / "solver-output.log")
    plugins = list(plugins or [])
    queue = CaseQueue(cases)
    groups: dict[str, tuple | None] = {}  # worker address -> the group it holds
    running: dict = {}  # future -> (worker address, the repeats of a case)
    count = 0
    waiting_since = None

    while queue or running:
        busy = {address for address, _ in running.values()}
        for address in worker_addresses(client):
            groups.setdefault(address, None)
            if address in busy or not queue:
                continue
            held = {key for other, key in groups.items() if other != address}
            batch = queue.take(groups[address], held)
            if not batch:
                continue
            groups[address] = batch[0].group
            future = client.submit(run_repeats_task, batch, instances.of(batch[0]), plugins, output,
                                   key=f"ocsuite-case-{count}", pure=False,
                                   workers=[address], allow_other_workers=True)
            count += 1
            running[future] = (address, batch)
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
            address, batch = running.pop(future)
            try:
                rows = future.result()
            except Exception as err:  # the worker died (KilledWorker) or the task could not run
                row = _failed_row(client, batch, err)
                rows = [row]
                queue.put_back([c for c in batch if c.case_id != row.case_id])
                groups.pop(address, None)  # a restarted worker comes back under a new address
            future.release()
            for row in rows:
                stats.record(row, store, progress)
    return stats


def worker_addresses(client) -> list[str]:
    return sorted(client.scheduler_info().get("workers", {}))


def _failed_row(client, batch: list[Case], err: Exception) -> Row:
    """The row of the repeat a dead task is charged with: the one its watchdog reported, else the first."""
    ids = {c.case_id for c in batch}
    timed_out = None
    for _ in range(20):  # the watchdog's event may trail the worker's death by a moment
        events = client.get_events(TIMEOUT_TOPIC)
        timed_out = next((msg["case_id"] for _, msg in events if msg.get("case_id") in ids), None)
        if timed_out is not None or type(err).__name__ != "KilledWorker":
            break
        time.sleep(0.1)
    case = next((c for c in batch if c.case_id == timed_out), batch[0])
    row = Row.for_case(case)
    if timed_out is not None:
        row.status, row.message = "timeout", f"no answer within {case.timeout_s:g} s; Dask worker ended"
    else:
        text = f"{type(err).__name__}: {err}".splitlines()[0][:300]
        row.status, row.message = "crashed", f"Dask worker died or the task failed ({text})"
    row.finish(0.0)
    return row
