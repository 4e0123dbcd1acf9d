"""The local executor: cases run in worker processes with a hard per-case timeout (or, for
debugging, in the command's own process: :func:`run_in_process`).

A worker that does not answer within the case's ``timeout_s`` is killed and replaced
(row status ``timeout``); a worker that dies (a segfault, an abort) gives a
``crashed`` row; the run goes on either way. Cases that share a built solver are
one solver group (``Case.group``): a group runs on one worker in plan order, so build
and warm-up happen once per group. A worker gets the repeats of a case together
(``Case.batch``), times their solves back to back and sends each row when it is
verified. It marks in shared memory which repeat it is on and since when: the time
limit applies to each repeat's solve (the first's with the build and warm-up) and to
each repeat's verification, and a crash or timeout costs the row of the repeat it
happened in; the case's other repeats without a row go back to the front of the queue.

SIGINT and SIGTERM are the run's alone (:func:`interruptible`): workers ignore them, so
that a Ctrl-C, which the terminal sends to every process of the group, does not turn
the cases in flight into ``crashed`` rows; the run stops its workers itself.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import signal
import sys
import time
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path
from typing import Callable, Iterator

from ocsuite.benchmarks.running.store import Instances, RunStore
from ocsuite.benchmarks.running.records import Case, Row

log = logging.getLogger("ocsuite")


def redirect_c_output(path: str) -> None:
    """Send this process's stdout and stderr (file descriptors 1 and 2) to ``path``:
    solver libraries print from C, past Python's sys.stdout."""
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


@contextlib.contextmanager
def c_output_to(path: str):
    """Temporarily redirect file descriptors 1 and 2 (see :func:`redirect_c_output`)."""
    saved = os.dup(1), os.dup(2)
    try:
        redirect_c_output(path)
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


def _worker_main(conn, plugins: list[str], output_path: str | None, progress) -> None:
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    if output_path:
        redirect_c_output(output_path)
    from ocsuite import registry
    from ocsuite.benchmarks.running.worker import Cache, run_repeats

    def mark(index: int) -> None:
        progress[0], progress[1] = index, time.monotonic()

    registry.load_plugins(plugins)
    cache = Cache()
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        cases, instance = message
        run_repeats(cases, instance, cache, mark, conn.send)


class _Worker:
    def __init__(self, ctx, plugins: list[str], output_path: str | None):
        self.conn, child = ctx.Pipe()
        # (position in the batch of the repeat being worked on, time.monotonic() when its step began)
        self.progress = ctx.Array("d", 2, lock=False)
        self.process = ctx.Process(target=_worker_main, args=(child, plugins, output_path, self.progress), daemon=True)
        self.process.start()
        child.close()
        self.batch: list[Case] = []     # the repeats sent
        self.waiting: list[Case] = []   # those without a row yet
        self.sent_at = 0.0
        self.spent = 0.0                # the wall_time_s of the rows received
        self.key: tuple | None = None

    def send(self, batch: list[Case], instances: Instances) -> None:
        self.batch, self.waiting, self.key, self.spent = batch, list(batch), batch[0].group, 0.0
        self.sent_at = self.progress[1] = time.monotonic()
        self.progress[0] = 0
        self.conn.send((batch, instances.of(batch[0])))

    def step_started(self) -> float:
        return max(self.sent_at, self.progress[1])

    def deadline(self) -> float:
        return self.step_started() + self.waiting[0].timeout_s

    def at_fault(self) -> Case:
        """The repeat whose step the worker was in (the first without a row from there on)."""
        index = int(self.progress[0])
        return next((c for c in self.batch[index:] if c in self.waiting), self.waiting[0])

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, BrokenPipeError):
            pass
        self.process.join(2)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(2)
        self.conn.close()


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """SIGINT or SIGTERM ended the run (a BaseException, like KeyboardInterrupt, so that no
    ``except Exception`` on the way can swallow it and let an incomplete run end as if done)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Signals:
    deferring = False            # within deferred_signals()
    deferred: int | None = None  # the signal that came meanwhile
    stopping = False             # a first signal has come
    last_words: Callable[[int], None] | None = None  # run on a second signal, before the process ends


@contextlib.contextmanager
def interruptible(last_words: Callable[[int], None] | None = None) -> Iterator[None]:
    """Within: SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, though never
    while a row is being stored (:func:`deferred_signals`), whatever dispositions the process
    inherited (a background job starts with SIGINT ignored). A second signal ends the
    process at once with status 128 + the signal, after ``last_words(signum)`` (which marks
    the run incomplete and removes temporary files); that loses no finished row either, as
    each is flushed when stored."""
    def handle(signum, _frame):
        if _Signals.stopping:
            if _Signals.last_words is not None:
                with contextlib.suppress(Exception):
                    _Signals.last_words(signum)
            os._exit(128 + signum)
        _Signals.stopping = True
        if _Signals.deferring:
            _Signals.deferred = signum
        else:
            raise Interrupted(signum)

    previous = {signum: signal.signal(signum, handle) for signum in STOP_SIGNALS}
    _Signals.last_words, _Signals.stopping = last_words, False
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _Signals.deferred, _Signals.last_words, _Signals.stopping = None, None, False


def set_last_words(last_words: Callable[[int], None] | None) -> None:
    """What a second signal runs before the process ends (within :func:`interruptible`)."""
    _Signals.last_words = last_words


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Within :func:`interruptible`: a signal that comes during the block interrupts the run
    once the block is done (storing a row, closing the run)."""
    _Signals.deferring = True
    try:
        yield
    finally:
        _Signals.deferring = False
    if _Signals.deferred is not None:
        signum, _Signals.deferred = _Signals.deferred, None
        raise Interrupted(signum)


@dataclass
class RunStats:
    cases: int = 0
    overhead_s: list[float] = field(default_factory=list)
    statuses: dict = field(default_factory=dict)

    def record(self, row: Row, store: RunStore, progress: Callable[[Row], None] | None) -> None:
        """Store a finished case's row, count it, log it and report it to the progress bar."""
        with deferred_signals():
            store.append(row)
            self.cases += 1
            self.statuses[row.status] = self.statuses.get(row.status, 0) + 1
            log.info("%s: %s (solve %.3g s)", row.case_id, row.status, row.solve_time_s)
            if progress:
                progress(row)


class CaseQueue:
    """Pending cases grouped by solver group, in plan order.

    A worker keeps the group it started until the group is done, and a group is never
    split between workers. So every built solver sees the same cases in the same order
    (build, warm-up, then the group's cases in plan order) whatever the executor and the
    number of workers: backends that keep state from call to call (qpOASES hot-starts
    from its previous working set) then give the same rows in every run.
    """

    def __init__(self, cases: list[Case]):
        self.groups: OrderedDict[tuple, deque] = OrderedDict()
        for case in cases:
            self.groups.setdefault(case.group, deque()).append(case)

    def __bool__(self) -> bool:
        return bool(self.groups)

    def take(self, own: tuple | None, held: set) -> list[Case]:
        """The next case of the worker's own group, else of the first group that no other
        worker holds, with its repeats (the following cases of equal ``Case.batch``); empty
        when every group left is held by another worker."""
        if own in self.groups:
            key = own
        else:
            key = next((k for k in self.groups if k not in held), None)
            if key is None:
                return []
        group = self.groups[key]
        batch = [group.popleft()]
        while group and group[0].batch == batch[0].batch:
            batch.append(group.popleft())
        if not group:
            del self.groups[key]
        return batch

    def put_back(self, cases: list[Case]) -> None:
        """Cases of one group that a dead worker left without a row: first in line again."""
        if cases:
            key = cases[0].group
            self.groups.setdefault(key, deque()).extendleft(reversed(cases))
            self.groups.move_to_end(key, last=False)


def _context():
    if sys.platform.startswith("linux"):
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["ocsuite.benchmarks.running.worker"])
        return ctx
    return mp.get_context("spawn")


def start_worker_server() -> None:
    """Start the process the workers are forked from now (Linux), so that its start and
    preload overlap the planning; the environment it keeps is this process's at this call."""
    if _context().get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def run_local(cases: list[Case], store: RunStore, instances: Instances, jobs: int = 1,
              plugins: list[str] | None = None, progress: Callable[[Row], None] | None = None) -> RunStats:
    """Run ``cases`` on ``jobs`` worker processes, appending each row to ``store``."""
    stats = RunStats()
    if not cases:
        return stats
    ctx = _context()
    output = str(store.dir / "solver-output.log")
    plugins = list(plugins or [])
    queue = CaseQueue(cases)
    workers = [_Worker(ctx, plugins, output) for _ in range(max(1, min(jobs, len(cases))))]

    def finish(worker: _Worker, row: Row, lost: bool = False) -> None:
        worker.waiting = [c for c in worker.waiting if c.case_id != row.case_id]
        if lost:  # the worker is gone: the case's other repeats without a row run again
            queue.put_back(worker.waiting)
            worker.waiting = []
        else:
            worker.spent += row.wall_time_s
            if not worker.waiting:  # the runner's time for the batch beyond the worker's, per row
                overhead = (time.monotonic() - worker.sent_at - worker.spent) / len(worker.batch)
                stats.overhead_s += [overhead] * len(worker.batch)
        stats.record(row, store, progress)

    def failed_row(worker: _Worker, status: str, message: str) -> Row:
        row = Row.for_case(worker.at_fault())
        row.status, row.message = status, message
        row.finish(time.monotonic() - worker.step_started())
        return row

    try:
        while queue or any(w.waiting for w in workers):
            for worker in workers:
                if not worker.waiting and queue:
                    held = {w.key for w in workers if w is not worker}
                    batch = queue.take(worker.key, held)
                    if batch:
                        worker.send(batch, instances)
            busy = [w for w in workers if w.waiting]
            deadline = min(w.deadline() for w in busy)
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy],
                         timeout=max(0.0, deadline - time.monotonic()))
            for index, worker in enumerate(workers):
                if not worker.waiting:
                    continue
                while worker.waiting:
                    try:  # only the pipe's errors: a failed write of the store must stop the run
                        if not worker.conn.poll():
                            break
                        row = worker.conn.recv()
                    except (EOFError, OSError):
                        break
                    finish(worker, row)
                if not worker.waiting:
                    continue
                if worker.process.sentinel in ready or not worker.process.is_alive():
                    worker.process.join(1)
                    code = worker.process.exitcode
                    row = failed_row(worker, "crashed", f"worker process died (exit code {code})")
                elif time.monotonic() >= worker.deadline():
                    timeout = worker.waiting[0].timeout_s
                    row = failed_row(worker, "timeout", f"no answer within {timeout:g} s; worker killed")
                    worker.kill()
                    # when the build or the first repeat ran out of time, the case's other repeats would
                    # build again and run out of time again: charged, not run (a later repeat that
                    # hangs once costs its own row only)
                    first = row.case_id == worker.batch[0].case_id
                    charged = [c for c in worker.waiting if c.case_id != row.case_id] if first else []
                    worker.waiting = [c for c in worker.waiting if c not in charged]
                    finish(worker, row, lost=True)
                    for case in charged:
                        stats.record(_charged_timeout(case, row, timeout), store, progress)
                    workers[index] = _Worker(ctx, plugins, output)
                    continue
                else:
                    continue
                worker.kill()
                finish(worker, row, lost=True)
                workers[index] = _Worker(ctx, plugins, output)
    finally:
        for worker in workers:
            if not worker.waiting:
                worker.stop()
            else:
                worker.kill()
    return stats


class _Raised:
    last: BaseException | None = None  # the exception a case raised in run_in_process


def raised_by_a_case(err: BaseException) -> bool:
    """Whether ``err`` is what a case raised in :func:`run_in_process` (and not bad input of the run)."""
    return err is _Raised.last


def run_in_process(cases: list[Case], store: RunStore, instances: Instances,
                   progress: Callable[[Row], None] | None = None) -> RunStats:
    """Run ``cases`` in this process (``ocsuite run --in-process``), for debugging a problem or
    a backend: no worker process, no time limit, what solvers print goes to this process's
    terminal, and the first exception a backend, smoother or model raises propagates with its
    traceback (a debugger stops where it was raised); the rows before it are stored. The
    cases run in the order one local worker runs them, with the same built solvers."""
    from ocsuite.benchmarks.running.worker import Cache, run_repeats

    stats = RunStats()
    cache = Cache()
    queue = CaseQueue(cases)
    group = None
    while queue:
        batch = queue.take(group, set())
        group = batch[0].group
        try:
            run_repeats(batch, instances.of(batch[0]), cache, deliver=lambda row: stats.record(row, store, progress),
                        raise_errors=True)
        except Exception as err:
            _Raised.last = err
            if hasattr(err, "add_note"):  # Python 3.11+
                err.add_note(f"ocsuite: raised by case {batch[0].case_id} (ocsuite run --in-process)")
            raise
    return stats


def _charged_timeout(case: Case, timed_out: Row, timeout: float) -> Row:
    """The row of a repeat not run because another repeat of its case ran out of time."""
    row = Row.for_case(case)
    row.status = "timeout"
    row.message = (f"not run: repeat {timed_out.repeat} of this case had no answer within {timeout:g} s (worker killed); "
                   "a new worker would build it again and run out of time again")
    row.finish(0.0)
    return row


def configure_log(directory: Path) -> logging.Handler:
    handler = logging.FileHandler(directory / "run.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    return handler
