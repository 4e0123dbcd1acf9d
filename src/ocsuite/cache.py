"""A disk cache for what a report recomputes from the same inputs: facts of a model alone
(a Monte-Carlo estimate, a simulated table) and figures drawn from unchanged data.

An entry is keyed by a hash of everything its value depends on: for :func:`cached`, the
function's module and name, its arguments, the ocsuite version and the source files of
the function's package, so an edited model is recomputed rather than read back. Entries
live under ``$OCSUITE_CACHE_DIR``, else ``$XDG_CACHE_HOME/ocsuite``, else
``~/.cache/ocsuite``, and are shared by every run and process of the user. A cache that
cannot be read or written is skipped: the value is computed as if it were cold. Each
report deletes the entries that no report has used for 30 days (:func:`prune`).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, TypeVar

from ocsuite import __version__

ENV = "OCSUITE_CACHE_DIR"
T = TypeVar("T")


def cache_dir() -> Path:
    if os.environ.get(ENV):
        return Path(os.environ[ENV])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ocsuite"


def digest(*parts) -> str:
    """SHA-256 of the parts: bytes as they are, anything else by its ``repr``."""
    h = hashlib.sha256()
    for part in parts:
        data = part if isinstance(part, bytes) else repr(part).encode()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def source_hash(path: Path) -> str:
    """Hash of a source file, or of the ``*.py`` files of a folder (a package's code), with the ocsuite version."""
    path = Path(path)
    files = sorted(path.glob("*.py")) if path.is_dir() else [path]
    return digest(__version__, *((p.name, p.read_bytes()) for p in files))


def _path(kind: str, key: str) -> Path:
    return cache_dir() / kind / key[:2] / key


def load(kind: str, key: str) -> bytes | None:
    path = _path(kind, key)
    try:
        data = path.read_bytes()
        os.utime(path)  # used: kept by prune()
        return data
    except OSError:
        return None


def store(kind: str, key: str, data: bytes) -> None:
    """Write an entry atomically (a reader never sees half of it); failures are ignored."""
    path = _path(kind, key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, delete=False) as fh:
            fh.write(data)
        os.replace(fh.name, path)
    except OSError:
        pass


def prune(max_age_days: float = 30.0) -> None:
    """Delete the entries not used for ``max_age_days`` (a nightly job's figures are new every night)."""
    limit = time.time() - max_age_days * 86400
    for path in cache_dir().glob("*/*/*"):
        try:
            if path.stat().st_mtime < limit:
                path.unlink()
        except OSError:
            pass


def cached(fn: Callable[..., T]) -> Callable[..., T]:
    """Cache a pure function of its (``repr``-able) arguments on disk, see the module's docstring."""
    folder = Path(sys.modules[fn.__module__].__file__).parent

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        key = digest(fn.__module__, fn.__qualname__, args, sorted(kwargs.items()), source_hash(folder))
        data = load("values", key)
        if data is not None:
            try:
                return pickle.loads(data)
            except Exception:  # an entry of another Python or numpy: recompute it
                pass
        value = fn(*args, **kwargs)
        store("values", key, pickle.dumps(value))
        return value

    return wrapper
