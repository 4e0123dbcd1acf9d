"""Backends that misbehave on purpose, registered only by the tests (OCSUITE_PLUGINS)."""

from __future__ import annotations

import ctypes
import time

from ocsuite.solvers.base import Backend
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

    def build(self, formulation, settings):
        return _Segfault()


class HangBackend(Backend):
    name, kinds = "test-hang", ("nlp",)

    def build(self, formulation, settings):
        return _Hang()


class SlowBackend(Backend):
    """casadi-ipopt answers, a quarter of a second late."""

    name, kinds = "test-slow", ("nlp",)

    def build(self, formulation, settings):
        return _Slow(CasadiNLPBackend("ipopt").build(formulation, settings))


BACKENDS = [SegfaultBackend(), HangBackend(), SlowBackend()]


class MissingBackend(Backend):
    """Needs a package that is not installed."""

    name, kinds, packages = "test-missing", ("nlp",), ("ocsuite_no_such_package",)

    def build(self, formulation, settings):  # pragma: no cover
        raise AssertionError("an unavailable backend is never built")


BACKENDS.append(MissingBackend())
