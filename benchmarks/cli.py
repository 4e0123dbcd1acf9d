"""The ``ocsuite`` command: list, run, merge, compare, report, history.

Bad input (a file, a key or an argument) ends the command with one line on stderr
naming what was wrong and what was expected, exit status 2, before anything is
written.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import os
import shlex
import sys
from dataclasses import replace
from pathlib import Path

from ocsuite.errors import InputError, one_line
from ocsuite.problems.instances import LIMITED, Limits, using_limits

DEFAULT_RESULTS = Path("results") / "runs"
EXECUTORS = ("local", "dask", "dask-local")
MAX_TIMEOUT_S = 86400.0


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, whichever subcommand
        self.exit(2, f"ocsuite: error: {one_line(message)}\n")


def _names(values: list[str] | None) -> list[str]:
    """Comma lists, repeatable; an empty name (``--backend ,``) is kept so that it is refused."""
    return [n.strip() for v in values or [] for n in v.split(",")]


def _examples(*commands: str) -> dict:
    """The ``--help`` epilog of a subcommand: its examples, one a line."""
    return {"epilog": "examples:\n" + "\n".join(f"  {c}" for c in commands),
            "formatter_class": argparse.RawDescriptionHelpFormatter}


def build_parser() -> argparse.ArgumentParser:
    from ocsuite import __version__

    parser = _Parser(prog="ocsuite", description="Benchmark suite for optimal-control problems from robotics papers.",
                     **_examples("ocsuite run", "ocsuite report results/runs/RUN_ID",
                                 "ocsuite history --history results/history.csv --since c47a34e"))
    parser.add_argument("--version", action="version", version=f"ocsuite {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    listing = sub.add_parser("list", help="problems, instances, backends and smoothers, and whether each is installed",
                             **_examples("ocsuite list", "ocsuite list --suites", "ocsuite list --profiles"))
    shown = listing.add_mutually_exclusive_group()
    shown.add_argument("--suites", action="store_true", help="list the bundled suites instead")
    shown.add_argument("--profiles", action="store_true",
                       help="list each backend's settings profiles instead: per profile, the solver options and the "
                            "factor on the instance files' verification tolerances it is judged at")

    run = sub.add_parser("run", help="run a suite (default: smoke) or instance files",
                         description="Run a suite (default: smoke) or instance files and write a run directory.\n"
                                     "A --problem that the default suite has no case of (a plugin's problem) runs that\n"
                                     "problem's bundled instance files, as --problem-file would; the run's first line says so.",
                         **_examples("ocsuite run --suite nightly --jobs 2",
                                     "ocsuite run --problem stiffness_shaping --backend casadi-ipopt --instance 'centre-*'",
                                     "ocsuite run --problem-file my.toml --out results/runs/mine",
                                     "ocsuite run --problem-file inverse_accommodation.toml --instance 'paper-*' --backend scipy-lsq",
                                     "ocsuite run --in-process --problem-file accommodation/inverse_accommodation.toml "
                                     "--instance random-n3/seed=200 --backend qpsolvers-daqp --smoother none",
                                     "ocsuite run --resume results/runs/20260101T000000Z-1a2b3c"))
    run.add_argument("--suite", help="a bundled suite by name (smoke, paper, nightly, scaling: a name without / and without the .toml "
                                     "suffix is always the bundled one, whatever the current directory holds) or the path "
                                     "of a suite file (default: smoke); refused with a --problem it has no case of")
    run.add_argument("--problem-file", action="append", metavar="FILE",
                     help="run the instances of this file (repeatable): a path, or a registered problem's bundled "
                          "instance file by name as suite entries name them (<paper package>/<file>, or the file name alone)")
    run.add_argument("--problem", action="append",
                     help="only these problems (comma list, repeatable); one that the default suite has no case of runs "
                          "its bundled instance files")
    run.add_argument("--instance", action="append", help="only instances matching these glob patterns")
    run.add_argument("--backend", action="append", help="only these backends")
    run.add_argument("--settings", action="append", help="only these settings profiles (default, high_accuracy)")
    run.add_argument("--smoother", action="append", help="only these smoothers")
    run.add_argument("--jobs", type=int, default=1, help="worker processes (default 1; with dask-local, the cluster's workers)")
    run.add_argument("--executor", choices=EXECUTORS, default="local",
                     help="local worker processes (default), a Dask cluster (dask, with --scheduler) or a new local Dask cluster")
    run.add_argument("--scheduler", metavar="ADDRESS", help="address of the Dask scheduler (with --executor dask)")
    run.add_argument("--repeats", type=int, help="repeats per case (overrides the suite)")
    run.add_argument("--timeout", type=float, metavar="S",
                     help="hard limit in seconds on each step of a case's repeats (build with warm-up, each repeat): the "
                          "worker is killed and replaced, the row says timeout (overrides the suite's timeout_s)")
    run.add_argument("--out", type=Path, help=f"run directory (default {DEFAULT_RESULTS}/<run_id>)")
    run.add_argument("--resume", type=Path, metavar="DIR", help="finish the run in DIR: run only its missing cases")
    run.add_argument("--shard", metavar="K/N", help="run only the K-th of N slices of the case matrix (whole solver groups, balanced)")
    run.add_argument("--shard-costs", type=Path, metavar="RUN_DIR",
                     help="balance the --shard slices by the case times of this earlier run (default: case counts)")
    run.add_argument("--no-report", action="store_true",
                     help="write the rows and tables but not the report (a shard whose merge is reported; "
                          "ocsuite report DIR writes it later)")
    run.add_argument("--in-process", action="store_true",
                     help="solve in this process, for debugging: no worker processes, no hard time limit, solver output on "
                          "the terminal, and the first exception a backend, smoother or model raises ends the run with "
                          "its traceback (rows as in a normal run; executor in-process)")
    defaults = Limits()
    for kind, (what, option) in LIMITED.items():
        run.add_argument(option, type=int, metavar="N", help=f"refuse more than N {what} (default {getattr(defaults, kind)})")

    merge = sub.add_parser("merge", help="join the run directories of shards into one run directory",
                           **_examples("ocsuite merge results/runs/merged shard-1 shard-2 shard-3"))
    merge.add_argument("out", type=Path, help="the merged run directory (missing or empty)")
    merge.add_argument("shards", type=Path, nargs="+", help="run directories of the shards")
    merge.add_argument("--allow-incomplete", action="store_true",
                       help="merge shards with cases not yet run, or with a shard of the plan missing "
                            "(the merged run is marked incomplete)")

    compare = sub.add_parser("compare", help="compare two stored runs; exit 1 on a regression",
                             **_examples("ocsuite compare results/baseline results/runs/RUN_ID",
                                         "ocsuite compare results/baseline results/runs/RUN_ID --fail-on success,missing --out compare.md"))
    compare.add_argument("base", type=Path, help="the run directory compared against (the baseline)")
    compare.add_argument("new", type=Path, help="the run directory under test")
    compare.add_argument("--factor", type=float, default=1.25, help="solve-time ratio that counts as slower (default 1.25)")
    compare.add_argument("--alpha", type=float, default=0.05, help="rank-test level with 3+ repeats (default 0.05)")
    compare.add_argument("--min-time", type=float, default=1e-3, help="medians below this many seconds are not timed (default 0.001)")
    compare.add_argument("--objective-rtol", type=float, default=1e-6, help="relative objective tolerance (default 1e-6)")
    compare.add_argument("--fail-on", default="time,success,objective,status,missing",
                         help="checks that fail the run (comma list of time, success, objective, status, missing)")
    compare.add_argument("--out", type=Path, metavar="FILE",
                         help="also write the Markdown report to FILE: a new file, or one an earlier compare wrote "
                              "(replaced); any other file is refused")

    report = sub.add_parser("report", help="write the report of a stored run (Markdown, HTML, CSV tables, figures)",
                            **_examples("ocsuite report results/runs/RUN_ID",
                                        "ocsuite report results/baseline --out results/",
                                        "ocsuite report results/runs/RUN_ID --compare results/baseline"))
    report.add_argument("run_dir", type=Path, help="the run directory to report on")
    report.add_argument("--out", type=Path, metavar="OUTDIR",
                        help="directory for the report (default: the run directory): missing, empty, a run directory "
                             "or one a report was written to (it holds report-files.csv)")
    report.add_argument("--compare", type=Path, metavar="BASE", help="add the comparison with this base run")

    history = sub.add_parser("history", help="the steps in solve time and success rate across the runs of a history table",
                             **_examples("ocsuite history --history results/history.csv",
                                         "ocsuite history --history results/history.csv --since c47a34e"))
    history.add_argument("--history", type=Path, default=DEFAULT_RESULTS / "history.csv", metavar="FILE",
                         help=f"the history table (default {DEFAULT_RESULTS / 'history.csv'})")
    history.add_argument("--since", metavar="COMMIT", help="only the changes at runs after the last run of this commit (a unique prefix)")
    return parser


def cmd_list(args: argparse.Namespace) -> int:
    from ocsuite import registry
    from ocsuite.problems import get_problem, problem_names
    from ocsuite.problems.instances import bundled_instance_files, load_instance_file

    if args.suites:
        return _list_suites()
    if args.profiles:
        return _list_profiles()
    print("problems and bundled instances:")
    for path in bundled_instance_files():
        instances = load_instance_file(path)
        print(f"  {path.name}: {_count(len(instances), 'instance')}")
        groups: dict[str, list] = {}
        for inst in instances:  # expanded instances (grids, draws) print as one group
            groups.setdefault(inst.name.split("/")[0] + ("/*" if "/" in inst.name else ""), []).append(inst)
        for name, members in groups.items():
            forms = ",".join(get_problem(members[0].problem).formulations(members[0]))
            count = f" ({_count(len(members), 'instance')})" if len(members) > 1 or name.endswith("/*") else ""
            print(f"    {members[0].problem}  {name}{count}  [{forms}]")
    print("known problems: " + ", ".join(problem_names()))
    from ocsuite.problems import broken_problems

    for name, error in sorted(broken_problems().items()):
        print(f"  {name}: unavailable ({error})")
    print("backends:")
    listed = sorted(registry.backends().items())
    name_width = max((len(name) for name, _ in listed), default=0)
    kinds_width = max((len(",".join(b.kinds)) for _, b in listed), default=0)
    for name, backend in listed:
        hint = "" if backend.available() else backend.install_hint()
        state = "available" if backend.available() else f"not installed{f' ({hint})' if hint else ''}"
        print(f"  {name:{name_width}s}  kinds={','.join(backend.kinds):{kinds_width}s}  {state}")
    for name, error in sorted(registry.broken_families().items()):
        print(f"  {name}: unavailable ({error})")
    print("smoothers:")
    for name, smoother in sorted(registry.smoother_registry().items()):
        print(f"  {name:22s} {'available' if smoother.available() else 'not installed'}")
    return 0


def _option_text(value) -> str:
    """An option's value as ``ocsuite list --profiles`` prints it: numbers in %g, dicts as {k=v, ...}."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}={_option_text(v)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _list_profiles() -> int:
    """Per backend, one line per settings profile: the factor on the verification tolerances
    and the solver options (Backend.options, Backend.tolerance_scale)."""
    from ocsuite import registry
    from ocsuite.backend import SETTINGS

    print("settings profiles: per backend and profile, the factor xF on the instance files' verification tolerances")
    print("(a row is judged at F times them) and the solver options (a formulation's own solver_options come on top):")
    backends = sorted(registry.backends().items())
    scales = {(name, settings): f"x{backend.tolerance_scale(settings):g}" for name, backend in backends for settings in SETTINGS}
    width, scale_width = max(len(name) for name in SETTINGS), max(len(text) for text in scales.values())
    for name, backend in backends:
        print(f"  {name}")
        for settings in SETTINGS:
            options = backend.options(settings)
            text = " ".join(f"{k}={_option_text(v)}" for k, v in options.items()) or "(no options: the solver's defaults)"
            print(f"    {settings:{width}s}  tolerances {scales[name, settings]:{scale_width}s}  {text}")
    for name, error in sorted(registry.broken_families().items()):
        print(f"  {name}: unavailable ({error})")
    return 0


def _list_suites() -> int:
    """The bundled suites: name, case count with the backends installed here, description."""
    from ocsuite.benchmarks.running.suite import SUITE_DIR, Selection, plan_suite
    from ocsuite.problems.instances import read_toml

    print("bundled suites (cases with the backends installed here):")
    for path in sorted(SUITE_DIR.glob("*.toml")):
        plan = plan_suite(path.stem, Selection())
        description = read_toml(path).get("description", "")
        print(f"  {path.stem:8s} {_count(len(plan.cases), 'case'):>11s}  {'history  ' if plan.history else ''}{description}".rstrip())
    return 0


def _progress_bar(total: int):
    if not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="case", file=sys.stderr)

    def update(row) -> None:
        bar.update(1)
        bar.set_postfix_str(f"{row.backend} {row.status}", refresh=False)

    return bar, update


INCOMPLETE = 3  # exit status of a run that stopped before every planned case had a row (not a signal)


def cmd_run(args: argparse.Namespace, argv: list[str]) -> int:
    from ocsuite.benchmarks.reporting import environment
    from ocsuite.benchmarks.running.runner import (Interrupted, configure_log, deferred_signals, interruptible, log,
                                                   raised_by_a_case, set_last_words, start_worker_server)
    from ocsuite.benchmarks.running.store import WriteFailed

    if args.jobs < 1:
        raise InputError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    if args.repeats is not None and args.repeats < 1:
        raise InputError(f"--repeats: expected a whole number >= 1, got {args.repeats}")
    if args.timeout is not None and not 0 < args.timeout <= MAX_TIMEOUT_S:
        raise InputError(f"--timeout: expected a number of seconds in (0, {MAX_TIMEOUT_S:g}], got {args.timeout}")
    if (args.executor == "dask") != bool(args.scheduler):
        raise InputError("--scheduler: expected an address with --executor dask, and only with it")
    if args.in_process:
        for flag, given in (("--executor", args.executor != "local"), ("--jobs", args.jobs != 1), ("--timeout", args.timeout)):
            if given:
                raise InputError(f"--in-process: expected no {flag} with it (the cases run one by one in this process, "
                                 "without a hard time limit)")
        args.executor = "in-process"
    cores = os.cpu_count() or 1
    if args.executor == "local" and args.jobs > cores:
        print(f"ocsuite: warning: --jobs {args.jobs} is above this machine's {cores} cores: timed solves share them",
              file=sys.stderr)

    environment.pin_threads()  # before any worker process or server starts (they inherit it), and before numpy loads
    if args.executor == "local":
        start_worker_server()
    store = None
    try:
        with interruptible():
            try:
                pending = _resume_plan(args, argv) if args.resume else _new_plan(args, argv)
            except Interrupted as stop:
                print("ocsuite: interrupted while planning; nothing written", file=sys.stderr)
                return 128 + stop.signum
            with _executor(args) as (workers, execute):
                store, cases = pending(workers)
                set_last_words(lambda signum: _last_words(args, store, signum))
                _cap_jobs(args, store, cases)
                instances = store.instances()
                handler = configure_log(store.dir)
                for warning in store.warnings:
                    log.warning(warning)
                    print(f"ocsuite: warning: {warning}", file=sys.stderr)
                bar, update = _progress_bar(len(cases))
                # nothing of the command's own runs while the workers time their solves: the
                # report's imports (pandas and its tables, about 0.5 s) wait for the last row
                try:
                    stats = execute(cases, store, instances, store.run_info().get("plugins", []), update)
                except Exception as err:
                    if raised_by_a_case(err) and hasattr(err, "add_note"):
                        err.add_note(f"ocsuite: the rows before it are stored; finish with: "
                                     f"{shlex.join(_resume_command(args, store))}")
                    raise
                finally:
                    with deferred_signals():
                        if store.failed is None:
                            store.update_run_info(complete=False)  # first, before anything else is written
                        store.close()
                        store.record_completeness()
                        if bar is not None:
                            bar.close()
                        handler.close()
            _append_history_when_complete(store)
            info = store.run_info()
            report = None
            if info.get("cases_done") and not args.no_report:
                from ocsuite.benchmarks.report import write_report

                report = write_report(store.dir)
    except Interrupted as stop:
        return _interrupted(args, store, stop.signum)
    except WriteFailed as err:  # a full disk, no permission: the rows on disk stay valid
        print(f"ocsuite: error: {one_line(str(err))}; the run stopped at its first failed write; "
              f"finish with: {shlex.join(_resume_command(args, store)) if store is not None else 'ocsuite run (again)'}",
              file=sys.stderr)
        return INCOMPLETE
    counts = ", ".join(f"{k} {v}" for k, v in sorted(stats.statuses.items())) or "nothing left to run"
    print(f"{store.dir}: {_count(stats.cases, 'case')} ({counts})")
    if args.no_report:
        print(f"report: not written (--no-report; ocsuite report {store.dir} writes it)")
    elif report is None:
        print("report: none (no case has a row)")
    else:
        _print_outcome(report.parent, report)
    if not info.get("complete"):  # whatever the path that got here, an incomplete run does not end as done
        print(f"ocsuite: the run is incomplete: {info.get('cases_done', '?')} of {info.get('cases_planned', '?')} cases "
              f"have a row; finish with: {shlex.join(_resume_command(args, store))}", file=sys.stderr)
        return INCOMPLETE
    return 0


def _cap_jobs(args: argparse.Namespace, store, cases: list) -> None:
    """More workers than solver groups can never help (a group is never split): cap them."""
    groups = len({case.group for case in cases})
    if args.executor == "local" and args.jobs > max(1, groups):
        print(f"ocsuite: warning: --jobs {args.jobs}: capped at {max(1, groups)}, the number of solver groups left to run "
              "(a group is never split between workers)", file=sys.stderr)
        args.jobs = max(1, groups)
        store.update_run_info(workers=args.jobs)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _resume_command(args: argparse.Namespace, store) -> list[str]:
    command = ["ocsuite", "run", "--resume", str(store.dir)]
    command += ["--in-process"] if args.executor == "in-process" else []
    command += ["--executor", args.executor] if args.executor not in ("local", "in-process") else []
    command += ["--scheduler", args.scheduler] if args.scheduler else []
    command += ["--jobs", str(args.jobs)] if args.jobs != 1 else []
    return command


def _last_words(args: argparse.Namespace, store, signum: int) -> None:
    """A second signal: the run is marked incomplete, the temporary files of a table being
    written are removed, and the process says how to finish it before it ends."""
    store.update_run_info(complete=False)
    for leftover in store.dir.glob("*.tmp"):
        leftover.unlink(missing_ok=True)
    os.write(2, (f"ocsuite: stopped by a second {signal_name(signum)}; finish with: "
                 f"{shlex.join(_resume_command(args, store))}\n").encode())


def signal_name(signum: int) -> str:
    import signal

    return signal.Signals(signum).name


def _interrupted(args: argparse.Namespace, store, signum: int) -> int:
    """Say how far an interrupted run got and how to finish it; exit status 128 + the signal."""
    if store is None:
        print("ocsuite: interrupted before the run started; nothing written", file=sys.stderr)
        return 128 + signum
    store.record_completeness()
    info = store.run_info()
    print(f"ocsuite: interrupted after {info['cases_done']} of {_count(info['cases_planned'], 'case')}; "
          f"finish with: {shlex.join(_resume_command(args, store))}", file=sys.stderr)
    return 128 + signum


def _append_history_when_complete(store) -> None:
    """A complete, unsliced run of a suite that keeps history joins the history table."""
    from ocsuite.benchmarks.comparing.history import append_history

    info = store.run_info()
    if info.get("history") and not info.get("shard") and info.get("complete"):
        append_history(store.dir)


def _resume_plan(args: argparse.Namespace, argv: list[str]):
    """Check the arguments and the run directory now; reopen it once the executor is up."""
    from ocsuite.benchmarks.running.store import RunStore

    given = [flag for flag, value in (("--suite", args.suite), ("--problem-file", args.problem_file), ("--out", args.out),
                                      ("--problem", args.problem), ("--instance", args.instance), ("--backend", args.backend),
                                      ("--settings", args.settings), ("--smoother", args.smoother),
                                      ("--repeats", args.repeats), ("--timeout", args.timeout),
                                      ("--shard", args.shard), ("--shard-costs", args.shard_costs)) if value]
    if given:
        raise InputError(f"--resume: expected no {given[0]} with it (the run directory fixes the cases)")
    store = RunStore.open(args.resume)

    from ocsuite import __version__

    made_by = store.run_info().get("ocsuite_version")
    if made_by != __version__:
        store.warnings.append(f"resuming a run made by ocsuite {made_by} with ocsuite {__version__}: its rows mix the two "
                              "versions (both are recorded in run.json: ocsuite_version and resumed)")

    def pending(workers: int):
        done = store.done_case_ids()
        cases = [replace(c, executor=args.executor, workers=workers) for c in store.cases() if c.case_id not in done]
        resumed = store.run_info().get("resumed", [])
        store.update_run_info(resumed=resumed + [{
            "utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "command": ["ocsuite", *argv], "executor": args.executor, "workers": workers, "ocsuite_version": __version__}])
        return store, cases

    return pending


def _new_plan(args: argparse.Namespace, argv: list[str]):
    """Plan the cases now (bad input stops here); write the run directory once the executor is up."""
    from ocsuite import registry
    from ocsuite.benchmarks.reporting import environment
    from ocsuite.benchmarks.running.store import RunStore
    from ocsuite.benchmarks.running.suite import Selection, plan_run

    if args.suite and args.problem_file:
        raise InputError("--problem-file: expected either --suite or --problem-file, not both")
    sel = Selection(
        problems=_names(args.problem), instances=_names(args.instance),
        backends=_names(args.backend), settings=_names(args.settings),
        smoothers=_names(args.smoother), repeats=args.repeats, timeout_s=args.timeout,
    )
    if args.suite == "":
        raise InputError("--suite: expected a suite name or a .toml path")
    plan = plan_run(args.suite, args.problem_file, sel)
    from ocsuite.benchmarks.running.records import plan_fingerprint

    full_plan = (plan_fingerprint(plan.cases), len(plan.cases))  # what merge checks the shards against
    shard = _shard(args.shard)
    if args.shard_costs is not None and shard is None:
        raise InputError("--shard-costs: expected --shard K/N with it")
    if shard is not None:
        from ocsuite.benchmarks.running.suite import shard_cases

        costs = _case_costs(args.shard_costs) if args.shard_costs is not None else None
        plan.cases = shard_cases(plan.cases, *shard, costs=costs)
        if not plan.cases:
            raise InputError(f"--shard: slice {args.shard} of this matrix is empty (it has fewer solver groups than slices)")
    run_id = environment.new_run_id()
    out = args.out or DEFAULT_RESULTS / run_id
    RunStore.check_new(out)
    for note in plan.notes:  # how the selection was read: the run's first lines
        print(note, flush=True)

    def pending(workers: int):
        cases = [replace(c, run_id=run_id, executor=args.executor, workers=workers) for c in plan.cases]
        info = environment.describe(run_id, ["ocsuite", *argv], plan.suite, plan.fingerprint(), args.executor, workers)
        info["threads"] = environment.pin_threads()
        info["plugins"] = registry.plugins()
        info["providers"] = environment.providers(cases)
        if plan.notes:
            info["notes"] = plan.notes
        info["shard"] = args.shard
        info["plan_hash"], info["plan_cases"] = full_plan
        if args.shard_costs is not None:
            info["shard_costs"] = str(args.shard_costs)
        info["history"] = plan.history
        info.update(complete=False, cases_planned=len(cases), cases_done=0)  # until the run says otherwise
        if args.scheduler:
            info["scheduler"] = args.scheduler
        return RunStore.create(out, cases, plan.sources, info), cases

    return pending


@contextlib.contextmanager
def _executor(args: argparse.Namespace):
    """``(workers, execute)`` for the chosen executor; ``execute(cases, store, instances, plugins, progress)``."""
    if args.executor == "in-process":
        from ocsuite.benchmarks.running.runner import run_in_process

        yield 1, lambda cases, store, instances, _plugins, progress: run_in_process(cases, store, instances, progress=progress)
        return
    if args.executor == "local":
        from ocsuite.benchmarks.running.runner import run_local

        yield args.jobs, lambda cases, store, instances, plugins, progress: run_local(
            cases, store, instances, jobs=args.jobs, plugins=plugins, progress=progress)
        return
    from ocsuite.benchmarks.running import dask_executor

    with contextlib.ExitStack() as stack:
        try:
            client = stack.enter_context(dask_executor.connect(args.scheduler, args.jobs))
        except OSError as err:
            raise InputError(f"--scheduler: cannot reach a Dask scheduler at {args.scheduler} ({err})") from None
        yield dask_executor.worker_count(client), lambda cases, store, instances, plugins, progress: dask_executor.run_dask(
            cases, store, instances, client, plugins=plugins, progress=progress)


def _case_costs(run_dir: Path) -> dict[str, float]:
    """case id -> wall time of that case in an earlier run (for balancing shards)."""
    from ocsuite.benchmarks.running.store import load_results

    frame, _ = load_results(run_dir)
    times = frame[["case_id", "wall_time_s"]].dropna()
    return dict(zip(times["case_id"], times["wall_time_s"].astype(float)))


def _shard(value: str | None) -> tuple[int, int] | None:
    if value is None:
        return None
    try:
        k, n = (int(part) for part in value.split("/"))
    except ValueError:
        raise InputError(f"--shard: expected K/N with whole numbers, got {value!r}") from None
    if not 1 <= k <= n:
        raise InputError(f"--shard: expected 1 <= K <= N, got {value!r}")
    return k, n


def cmd_merge(args: argparse.Namespace) -> int:
    """Merge the shards' run directories into OUT (missing or empty), then report it."""
    from ocsuite.benchmarks.report import write_report
    from ocsuite.benchmarks.running.store import merge_runs

    store = merge_runs(args.out, args.shards, allow_incomplete=args.allow_incomplete)
    _append_history_when_complete(store)
    report = write_report(store.dir)
    info = store.run_info()
    state = "complete" if info["complete"] else "incomplete"
    missing = info.get("shards_missing") or []
    state += f"; shard {', '.join(missing)} missing" if missing else ""
    print(f"{store.dir}: {info['cases_done']} of {_count(info['cases_planned'], 'case')} from "
          f"{_count(len(args.shards), 'shard')} ({state}); report {report}")
    if info["cases_done"] < info["cases_planned"]:  # an incomplete merge, asked for, still does not end as done
        print(f"ocsuite: the merged run is incomplete: {info['cases_done']} of {info['cases_planned']} cases have a row",
              file=sys.stderr)
        return INCOMPLETE
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Compare two runs. With ``--out FILE`` the Markdown is also written to FILE, atomically:
    a new file, or one an earlier ``ocsuite compare`` wrote (its first line ``# Comparison: ``),
    which is replaced, as a user re-running a comparison expects; a directory, a file in no
    directory or any other existing file is refused before anything is compared."""
    from ocsuite.benchmarks.comparing.compare import CHECKS, Thresholds, compare, render
    from ocsuite.benchmarks.running.store import check_compare_out, write_text_atomic

    fail_on = tuple(n.strip() for n in args.fail_on.split(","))
    for name in fail_on:
        if name not in CHECKS:
            raise InputError(f"--fail-on: {'unknown check ' + repr(name) if name else 'expected a non-empty check name'} "
                             f"(expected a comma list of: {', '.join(CHECKS)})")
    if not args.factor > 1:
        raise InputError(f"--factor: expected a ratio above 1, got {args.factor}")
    if not 0 < args.alpha < 1:
        raise InputError(f"--alpha: expected a level in (0, 1), got {args.alpha}")
    if args.min_time < 0 or args.objective_rtol < 0:
        raise InputError("--min-time, --objective-rtol: expected non-negative numbers")
    if args.out:
        check_compare_out(args.out)
    thresholds = Thresholds(factor=args.factor, alpha=args.alpha, min_time_s=args.min_time,
                            objective_rtol=args.objective_rtol, fail_on=fail_on)
    result = compare(args.base, args.new, thresholds)
    text = render(result, args.base, args.new, thresholds)
    if args.out:
        write_text_atomic(args.out, text)
    print(text, end="")
    return 1 if any(not r.get("ignored") for r in result.regressions) else 0


def cmd_report(args: argparse.Namespace) -> int:
    from ocsuite.benchmarks.report import write_report
    from ocsuite.benchmarks.running.store import load_run

    path = write_report(args.run_dir, args.out, base=args.compare)
    run = load_run(args.run_dir)
    frame, info = run.frame, run.info
    left_out = f"; {_count(run.left_out, 'bad line')} of rows.jsonl left out" if run.left_out else ""
    print(f"run {info.get('run_id', '?')} (suite {info.get('suite', '?')}): {_count(len(frame), 'row')}{left_out}")
    _print_outcome(args.run_dir, path, frame)
    return 0


def _print_outcome(run_dir: Path, report: Path, frame=None) -> None:
    """What a user reads first: the successes and the false ones by backend, the claims by
    scope, how many failures are known limitations, and where the report, the dashboard and
    the tables are."""
    import pandas as pd

    from ocsuite.benchmarks.reporting.claims import scope_summary
    from ocsuite.benchmarks.reporting.summary import limitations_line, success_line
    from ocsuite.benchmarks.running.store import load_run, report_files

    frame = load_run(run_dir).frame if frame is None else frame
    out = report.parent
    tables = out / "tables"
    # a run without claims has no claims table (a claims.csv there is an earlier report's)
    claims = (pd.read_csv(tables / "claims.csv", keep_default_na=False)
              if os.path.join("tables", "claims.csv") in report_files(out) else pd.DataFrame())
    print(success_line(frame))
    limitations = limitations_line(frame)
    if limitations:
        print(limitations)
    print(scope_summary(claims))
    print(f"report: {report}")
    print(f"dashboard: {report.with_suffix('.html')}")
    print(f"tables: {tables}{os.sep} ({_count(len(list(tables.glob('*.csv'))), 'CSV file')})")


def cmd_history(args: argparse.Namespace) -> int:
    from ocsuite.benchmarks.comparing.history import change_rows, changes, load_history, since

    if not args.history.is_file():
        raise InputError(f"--history: {args.history}: no such history table (a complete run of a suite with "
                         "history = true writes one beside its run directory)")
    history = load_history(args.history)
    found = changes(history)
    if args.since is not None:
        found = since(history, found, args.since)
    suites = sorted(history["suite"].dropna().unique())
    print(f"{args.history}: {_count(history['run_id'].nunique(), 'run')} of suite{'' if len(suites) == 1 else 's'} "
          f"{', '.join(suites)}; {_count(len(found), 'change')}{f' after commit {args.since}' if args.since else ''}")
    rows = [[suite, *row] if len(suites) > 1 else row for suite, row in zip(found["suite"], change_rows(found))]
    widths = [max(len(row[k]) for row in rows) for k in range(len(rows[0]))] if rows else []
    for row in rows:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip())
    return 0


def _run_limits(args: argparse.Namespace) -> Limits:
    """The limits of ``ocsuite run``: the defaults, raised or lowered by ``--max-*``."""
    given = {}
    for kind, (_, option) in LIMITED.items():
        value = getattr(args, option[2:].replace("-", "_"))
        if value is not None and value < 1:
            raise InputError(f"{option}: expected a whole number >= 1, got {value}")
        if value is not None:
            given[kind] = value
    return replace(Limits(), **given)


def _check_paths(args: argparse.Namespace) -> None:
    """A path argument that is a symlink loop (or runs into one) gets one line."""
    for name, value in vars(args).items():
        for path in value if isinstance(value, list) else [value]:
            if not isinstance(path, Path):
                continue
            try:
                path.resolve()
            except (RuntimeError, OSError) as err:  # RuntimeError: Python < 3.13's "Symlink loop"
                option = name if name in ("out", "shards", "base", "new", "run_dir") else f"--{name.replace('_', '-')}"
                option = f"--{option}" if option == "out" else option
                raise InputError(f"{option}: {path}: cannot be resolved ({getattr(err, 'strerror', None) or err}); "
                                 "expected a path that is not a symlink loop") from None


def _raised_by_a_case(err: BaseException) -> bool:
    """An exception a case raised in ``run --in-process``: it goes up with its traceback, never as bad input."""
    runner = sys.modules.get("ocsuite.benchmarks.running.runner")
    return runner is not None and runner.raised_by_a_case(err)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _check_paths(args)
        if args.command == "list":
            return cmd_list(args)
        if args.command == "run":
            with using_limits(_run_limits(args)):
                return cmd_run(args, argv)
        if args.command == "compare":
            return cmd_compare(args)
        if args.command == "merge":
            return cmd_merge(args)
        if args.command == "history":
            return cmd_history(args)
        return cmd_report(args)
    except InputError as err:
        if _raised_by_a_case(err):
            raise
        print(f"ocsuite: error: {one_line(str(err))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader (``| head``) went away: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:
        if err.filename is None or _raised_by_a_case(err):  # a bug, or a case's (--in-process): with its traceback
            raise
        print(f"ocsuite: error: {one_line(str(err.filename))}: cannot be read or written ({err.strerror})", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
