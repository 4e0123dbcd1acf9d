"""Backends and smoothers behind one registry.

Each backend family lives in its own module and lists its instances in ``BACKENDS``.
Families register through the entry-point group ``ocsuite.backends`` (each entry point
names a ``BACKENDS`` list), the bundled ones included, so another distribution adds a
backend without touching this repository; the registry says what exists and what is
installed. Extra modules (for example test-only backends) are loaded with
:func:`load_plugins`, or from the comma-separated module names in the
``OCSUITE_PLUGINS`` environment variable.
"""

from __future__ import annotations

if __name__ != "ocsuite.solvers":  # the folder is a part of ocsuite, not a package of its own
    raise ImportError(f"{__name__}: import ocsuite.solvers instead (install the ocsuite distribution)")

import importlib
import os

from ocsuite.solvers import smoothers
from ocsuite.solvers.base import Backend

ENTRY_POINT_GROUP = "ocsuite.backends"

PLUGIN_ENV = "OCSUITE_PLUGINS"
_BACKENDS: dict[str, Backend] = {}
_SMOOTHERS: dict[str, smoothers.Smoother] = {}
_PLUGINS: list[str] = []
_LOADED = False


def _registry() -> None:
    """Fill the registry on first use, not at import: a backend module that imports
    ``ocsuite.solvers.base`` must not find the registry half loaded."""
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    _load_entry_points()
    for smoother in smoothers.SMOOTHERS:
        register_smoother(smoother)
    load_plugins([m.strip() for m in os.environ.get(PLUGIN_ENV, "").split(",") if m.strip()])


def register_backend(backend: Backend) -> None:
    _BACKENDS[backend.name] = backend


def register_smoother(smoother: smoothers.Smoother) -> None:
    _SMOOTHERS[smoother.name] = smoother


def load_plugins(modules: list[str]) -> None:
    """Import modules whose ``BACKENDS`` / ``SMOOTHERS`` lists join the registry (after the
    registered families, so a plugin may replace a backend of the same name)."""
    _registry()
    for name in modules:
        if not name or name in _PLUGINS:
            continue
        try:
            module = importlib.import_module(name)
        except ImportError as err:
            from ocsuite.problems.errors import InputError

            raise InputError(f"{PLUGIN_ENV}: cannot import backend module {name!r} ({err})") from None
        for backend in getattr(module, "BACKENDS", []):
            register_backend(backend)
        for smoother in getattr(module, "SMOOTHERS", []):
            register_smoother(smoother)
        _PLUGINS.append(name)


def plugins() -> list[str]:
    _registry()
    return list(_PLUGINS)


def backends() -> dict[str, Backend]:
    _registry()
    return dict(_BACKENDS)


def get_backend(name: str) -> Backend:
    _registry()
    return _BACKENDS[name]


def smoother_registry() -> dict[str, smoothers.Smoother]:
    _registry()
    return dict(_SMOOTHERS)


def get_smoother(name: str) -> smoothers.Smoother:
    _registry()
    return _SMOOTHERS[name]


def _load_entry_points() -> None:
    from ocsuite import load_entry_points, mark_broken

    for where, family in load_entry_points(ENTRY_POINT_GROUP):
        members = list(family) if isinstance(family, (list, tuple)) else None
        if members is None or not all(isinstance(b, Backend) for b in members):
            mark_broken(ENTRY_POINT_GROUP, where.split(":", 1)[1].split(" ", 1)[0],
                        f"entry point {where}: expected a list of Backend objects")
            continue
        for backend in members:
            register_backend(backend)


def broken_families() -> dict[str, str]:
    """Entry points of ``ocsuite.backends`` that could not be used, with why."""
    from ocsuite import broken_entry_points

    _registry()
    return broken_entry_points(ENTRY_POINT_GROUP)
