"""What is registered: backends and smoothers, found through entry points, and the
distributions that provided them.

Every part of ocsuite finds backends here, by name, and never imports a backend family:
a family is a module that lists its :class:`~ocsuite.backend.Backend` objects in
``BACKENDS`` and registers it under the entry-point group ``ocsuite.backends``
(smoothers: ``SMOOTHERS`` under ``ocsuite.smoothers``). The bundled families register
there too (``pyproject.toml``), so another distribution adds a backend without touching
this repository. Extra modules (for example test-only backends) are loaded with
:func:`load_plugins`, or from the comma-separated module names in the ``OCSUITE_PLUGINS``
environment variable. An entry point whose import fails is left out and kept, with its
one-line error, in :func:`broken_entry_points`: ``ocsuite list`` shows it as unavailable and
every command that does not need it works. Problems register under ``ocsuite.problems``
(see :mod:`ocsuite.problems`).
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import os
from typing import Any

from ocsuite.backend import Backend, Smoother
from ocsuite.errors import InputError

BACKEND_GROUP = "ocsuite.backends"
SMOOTHER_GROUP = "ocsuite.smoothers"
PLUGIN_ENV = "OCSUITE_PLUGINS"

_BROKEN: dict[str, dict[str, str]] = {}
_PROVIDERS: dict[tuple[str, str], str] = {}  # (group, object name) -> "distribution version" (or "module m")
_BACKENDS: dict[str, Backend] = {}
_SMOOTHERS: dict[str, Smoother] = {}
_PLUGINS: list[str] = []
_LOADED = False


@functools.lru_cache(maxsize=None)
def installed_version(name: str) -> str | None:
    """The installed version of the distribution ``name`` (None where it is not installed)."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _provider(point: importlib.metadata.EntryPoint) -> str:
    dist = getattr(point, "dist", None)
    if dist is None:
        return f"module {point.module}"
    # Name and Version from the metadata's headers alone: ``dist.metadata`` parses the whole
    # file, long description included (ocsuite's holds the README), at every access
    text = dist.read_text("METADATA") or dist.read_text("PKG-INFO") or ""
    headers = dict(line.split(": ", 1) for line in text.split("\n\n", 1)[0].splitlines()
                   if ": " in line and not line[:1].isspace())
    if headers.get("Name") and headers.get("Version"):
        return f"{headers['Name']} {headers['Version']}"
    return f"{dist.metadata['Name']} {dist.version}"


def load_entry_points(group: str) -> list[tuple[str, Any, str]]:
    """(entry point, loaded object, providing distribution and version) for every entry point
    of ``group`` that loads, by name; a failing one is kept in :func:`broken_entry_points`."""
    loaded = []
    _BROKEN.setdefault(group, {})
    for point in sorted(importlib.metadata.entry_points(group=group), key=lambda p: (p.name, p.value)):
        source = _provider(point)
        where = f"{group}:{point.name} ({point.value}) of {source}"
        try:
            loaded.append((where, point.load(), source))
        except Exception as err:  # any import-time failure of someone else's package
            mark_broken(group, point.name, f"entry point {where}: cannot load it ({type(err).__name__}: {err})")
    return loaded


def mark_broken(group: str, name: str, error: str) -> None:
    """Record an entry point of ``group`` that cannot be used, with the one line saying why."""
    _BROKEN.setdefault(group, {})[name] = error.splitlines()[0] if error else error


def broken_entry_points(group: str) -> dict[str, str]:
    """Entry-point name -> the one-line error, for the entry points of ``group`` that failed."""
    return dict(_BROKEN.get(group, {}))


def record_provider(group: str, name: str, provider: str) -> None:
    _PROVIDERS[(group, name)] = provider


def provider(group: str, name: str) -> str | None:
    """The distribution and version (``"ocsuite 0.1.0"``), or ``"module m"`` for a plugin
    module, that registered ``name`` in ``group`` (None where nothing did)."""
    if group != "ocsuite.problems":
        _registry()
    return _PROVIDERS.get((group, name))


def _registry() -> None:
    """Fill the registry on first use, not at import: a backend module that imports
    :mod:`ocsuite.backend` must not find the registry half loaded."""
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    _load_group(BACKEND_GROUP, Backend, register_backend)
    _load_group(SMOOTHER_GROUP, Smoother, register_smoother)
    load_plugins([m.strip() for m in os.environ.get(PLUGIN_ENV, "").split(",") if m.strip()])


def _load_group(group: str, kind: type, register) -> None:
    from ocsuite.backend import check_backend_members

    for where, family, source in load_entry_points(group):
        point = where.split(":", 1)[1].split(" ", 1)[0]
        members = list(family) if isinstance(family, (list, tuple)) else None
        if members is None or not all(isinstance(b, kind) for b in members):
            mark_broken(group, point, f"entry point {where}: expected a list of {kind.__name__} objects")
            continue
        missing = [f"{b.name or type(b).__name__}: {m}" for b in members for m in check_backend_members(b)] if kind is Backend else []
        if missing:
            mark_broken(group, point, f"entry point {where}: {missing[0]}")
            continue
        for member in members:
            register(member)
            record_provider(group, member.name, source)


def register_backend(backend: Backend) -> None:
    _BACKENDS[backend.name] = backend


def register_smoother(smoother: Smoother) -> None:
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
            raise InputError(f"{PLUGIN_ENV}: cannot import backend module {name!r} ({err})") from None
        for backend in getattr(module, "BACKENDS", []):
            register_backend(backend)
            record_provider(BACKEND_GROUP, backend.name, f"module {name}")
        for smoother in getattr(module, "SMOOTHERS", []):
            register_smoother(smoother)
            record_provider(SMOOTHER_GROUP, smoother.name, f"module {name}")
        _PLUGINS.append(name)


def plugins() -> list[str]:
    _registry()
    return list(_PLUGINS)


def backends() -> dict[str, Backend]:
    """Every registered backend, by name."""
    _registry()
    return dict(_BACKENDS)


def get_backend(name: str) -> Backend:
    _registry()
    return _BACKENDS[name]


def smoother_registry() -> dict[str, Smoother]:
    _registry()
    return dict(_SMOOTHERS)


def get_smoother(name: str) -> Smoother:
    _registry()
    return _SMOOTHERS[name]


def broken_families() -> dict[str, str]:
    """Entry points of ``ocsuite.backends`` that could not be used, with why."""
    _registry()
    return broken_entry_points(BACKEND_GROUP)
