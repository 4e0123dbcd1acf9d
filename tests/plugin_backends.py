"""Backends that misbehave on purpose, registered only by the tests (OCSUITE_PLUGINS)."""

from __future__ import annotations

import ctypes
import time
from pathlib import Path

import numpy as np

from ocsuite.backend import Backend, Profile
from ocsuite.solvers.casadi_nlp import PROFILES as CASADI_PROFILES
from ocsuite.solvers.casadi_nlp import CasadiNLPBackend


class _Segfault:
    def solve(self, data):
        ctypes.string_at(0)  # reads address 0: SIGSEGV


class _Hang:
    def solve(self, data):
        time.sleep(3600)


class _Slow:
    def __init__(self, inner):
        self.inner = inner

    def solve(self, data):
        time.sleep(0.25)
        return self.inner.solve(data)


class SegfaultBackend(Backend):
    name, kinds = "test-segfault", ("nlp",)

    def build(self, formulation, settings, time_limit_s=None):
        return _Segfault()


class HangBackend(Backend):
    name, kinds = "test-hang", ("nlp",)

    def build(self, formulation, settings, time_limit_s=None):
        return _Hang()


class SlowBackend(Backend):
    """casadi-ipopt answers, a quarter of a second late."""

    name, kinds = "test-slow", ("nlp",)

    def build(self, formulation, settings, time_limit_s=None):
        return _Slow(CasadiNLPBackend("ipopt").build(formulation, settings, time_limit_s))


BACKENDS = [SegfaultBackend(), HangBackend(), SlowBackend()]


class MissingBackend(Backend):
    """Needs a package that is not installed."""

    name, kinds, packages = "test-missing", ("nlp",), ("ocsuite_no_such_package",)

    def build(self, formulation, settings, time_limit_s=None):  # pragma: no cover
        raise AssertionError("an unavailable backend is never built")


BACKENDS.append(MissingBackend())


# -- backends that show the order of a worker's steps -------------------------------------------
# Both write into the working directory, where a worker process starts too (its parent's).
EVENTS = Path("test-events.log")  # one line per build and solve, appended by every process


def record_event(what: str) -> None:
    with EVENTS.open("a") as fh:
        fh.write(what + "\n")


class _Recording:
    def __init__(self, inner):
        self.inner = inner

    def solve(self, data):
        record_event("solve")
        return self.inner.solve(data)


class RecordingBackend(Backend):
    """casadi-ipopt, each build and solve recorded in the events file."""

    name, kinds = "test-recording", ("nlp",)

    def build(self, formulation, settings, time_limit_s=None):
        record_event("build")
        return _Recording(CasadiNLPBackend("ipopt").build(formulation, settings, time_limit_s))


class _Once:
    def __init__(self, inner, name: str, fault):
        self.inner, self.name, self.fault, self.calls = inner, name, fault, 0

    def solve(self, data):
        self.calls += 1
        marker = Path(f"test-once-{self.name}")
        if self.calls == 3 and not marker.exists():  # the warm-up, repeat 0, then repeat 1
            marker.touch()
            self.fault()
        return self.inner.solve(data)


class OnceBackend(Backend):
    """casadi-ipopt, except that the solve of repeat 1 of the first case it is given crashes or
    hangs, once per working directory."""

    kinds = ("nlp",)

    def __init__(self, name: str, fault):
        self.name, self.fault = name, fault

    def build(self, formulation, settings, time_limit_s=None):
        return _Once(CasadiNLPBackend("ipopt").build(formulation, settings, time_limit_s), self.name, self.fault)


BACKENDS += [RecordingBackend(), OnceBackend("test-crash-once", lambda: ctypes.string_at(0)),
             OnceBackend("test-hang-once", lambda: time.sleep(3600))]


# -- backends whose failure has a text of several lines ------------------------------------------
def error_text(lines: int) -> str:
    """A failure's text of ``lines`` numbered lines (line 0 names it)."""
    return "\n".join(["the solver failed on purpose"] + [f"detail line {k}: " + "x" * 60 for k in range(1, lines)])


class _Raises:
    def __init__(self, text: str):
        self.text = text

    def solve(self, data):
        raise RuntimeError(self.text)


class MultilineErrorBackend(Backend):
    """Raises a RuntimeError whose text has ``lines`` lines, at every solve."""

    kinds = ("nlp",)

    def __init__(self, name: str, lines: int):
        self.name, self.lines = name, lines

    def build(self, formulation, settings, time_limit_s=None):
        return _Raises(error_text(self.lines))


# 5 lines: kept whole in the row's message; 100 lines (about 7000 characters): past the limit
BACKENDS += [MultilineErrorBackend("test-error-short", 5), MultilineErrorBackend("test-error-long", 100)]


# -- a solve that would run for minutes: only its time limit stops it ------------------------------
# A tolerance Ipopt never reaches, no acceptable point, and a quasi-Newton Hessian that keeps it
# stepping: on a stiffness-shaping point it iterates for minutes (68000 iterations in 90 s).
ENDLESS_IPOPT = {"ipopt.tol": 1e-300, "ipopt.acceptable_iter": 0, "ipopt.max_iter": 10**9,
                 "ipopt.hessian_approximation": "limited-memory"}


class EndlessIpoptBackend(CasadiNLPBackend):
    """casadi-ipopt with ENDLESS_IPOPT over its profiles: its solves end at the time limit."""

    def __init__(self):
        super().__init__("ipopt", kinds=("nlp",))
        self.name = "test-endless-ipopt"
        self.profiles = {name: Profile({"ipopt": {**profile.options["ipopt"], **ENDLESS_IPOPT}}, profile.tolerance_scale)
                         for name, profile in CASADI_PROFILES.items()}


BACKENDS.append(EndlessIpoptBackend())


# -- a solve that holds a big array: its case's peak memory is that much higher --------------------
BIG_ARRAY_MB = 200


class _BigArray:
    def __init__(self, inner):
        self.inner = inner

    def solve(self, data):
        block = np.ones(BIG_ARRAY_MB * 2**20 // 8)  # written, so every page is resident (np.zeros would not be)
        try:
            return self.inner.solve(data)
        finally:
            del block


class BigArrayBackend(Backend):
    """casadi-ipopt, each solve holding a BIG_ARRAY_MB array (freed when it returns)."""

    name, kinds = "test-big-array", ("nlp",)

    def build(self, formulation, settings, time_limit_s=None):
        return _BigArray(CasadiNLPBackend("ipopt").build(formulation, settings, time_limit_s))


BACKENDS.append(BigArrayBackend())
