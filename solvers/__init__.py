"""Backends and smoothers behind one registry.

Each backend family lives in its own module and lists its instances in ``BACKENDS``;
the registry below says what exists and what is installed. Extra modules (for
example test-only backends) are loaded with :func:`load_plugins`, or from the
comma-separated module names in the ``OCSUITE_PLUGINS`` environment variable.
"""

from __future__ import annotations

import importlib
import os

from solvers import casadi_nlp, controllers, qp, scipy_nlp, smoothers
from solvers.base import Backend

PLUGIN_ENV = "OCSUITE_PLUGINS"
_BACKENDS: dict[str, Backend] = {}
_SMOOTHERS: dict[str, smoothers.Smoother] = {}
_PLUGINS: list[str] = []


def register_backend(backend: Backend) -> None:
    _BACKENDS[backend.name] = backend


def register_smoother(smoother: smoothers.Smoother) -> None:
    _SMOOTHERS[smoother.name] = smoother


def load_plugins(modules: list[str]) -> None:
    """Import modules whose ``BACKENDS`` / ``SMOOTHERS`` lists join the registry."""
    for name in modules:
        if not name or name in _PLUGINS:
            continue
        try:
            module = importlib.import_module(name)
        except ImportError as err:
            from problems.errors import InputError

            raise InputError(f"{PLUGIN_ENV}: cannot import backend module {name!r} ({err})") from None
        for backend in getattr(module, "BACKENDS", []):
            register_backend(backend)
        for smoother in getattr(module, "SMOOTHERS", []):
            register_smoother(smoother)
        _PLUGINS.append(name)


def plugins() -> list[str]:
    return list(_PLUGINS)


def backends() -> dict[str, Backend]:
    return dict(_BACKENDS)


def get_backend(name: str) -> Backend:
    return _BACKENDS[name]


def smoother_registry() -> dict[str, smoothers.Smoother]:
    return dict(_SMOOTHERS)


def get_smoother(name: str) -> smoothers.Smoother:
    return _SMOOTHERS[name]


for _module in (casadi_nlp, scipy_nlp, qp, controllers):
    for _backend in _module.BACKENDS:
        register_backend(_backend)
for _smoother in smoothers.SMOOTHERS:
    register_smoother(_smoother)
load_plugins([m.strip() for m in os.environ.get(PLUGIN_ENV, "").split(",") if m.strip()])
