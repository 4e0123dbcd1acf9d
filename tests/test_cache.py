"""The disk cache of model facts and figures (``ocsuite.cache``)."""

import os
import time

from ocsuite.plotting import cached_figures
from ocsuite import cache

CALLS = []


def _square(x, offset=0):
    CALLS.append(x)
    return x * x + offset


def test_a_value_is_computed_once_per_arguments(tmp_path, monkeypatch):
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path))
    CALLS.clear()
    square = cache.cached(_square)
    assert square(3) == 9 and square(3) == 9 and CALLS == [3]
    assert square(3, offset=1) == 10 and square(4) == 16 and CALLS == [3, 3, 4]
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path / "other"))  # another user's cache: computed again
    assert square(3) == 9 and CALLS == [3, 3, 4, 3]


def test_a_cache_that_cannot_be_written_or_read_is_skipped(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path / "file" / "cache"))
    CALLS.clear()
    square = cache.cached(_square)
    assert square(2) == 4 and square(2) == 4 and CALLS == [2, 2]
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path / "c"))
    assert square(5) == 25
    for entry in (tmp_path / "c").rglob("*"):
        if entry.is_file():
            entry.write_bytes(b"not a pickle")
    assert square(5) == 25 and CALLS[-2:] == [5, 5]


def test_entries_unused_for_a_month_are_pruned(tmp_path, monkeypatch):
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path))
    cache.store("values", "ab" * 32, b"old")
    cache.store("values", "cd" * 32, b"new")
    old = next(tmp_path.rglob("abab*"))
    os.utime(old, (time.time() - 40 * 86400,) * 2)
    cache.prune()
    assert not old.exists() and cache.load("values", "cd" * 32) == b"new"


def test_the_key_holds_the_source(tmp_path):
    (tmp_path / "model.py").write_text("A = 1\n")
    before = cache.source_hash(tmp_path)
    cache.source_hash.cache_clear()
    (tmp_path / "model.py").write_text("A = 2\n")
    assert cache.source_hash(tmp_path) != before


def test_figures_are_drawn_once_per_inputs(tmp_path, monkeypatch):
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path / "cache"))
    drawn = []

    def draw(out):
        drawn.append(out)
        (out / "f.png").write_bytes(b"png of " + str(len(drawn)).encode())
        return [("a figure", out / "f.png")]

    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir()
    second.mkdir()
    assert cached_figures("f", ("data", 1), lambda: draw(first), first) == [("a figure", first / "f.png")]
    assert cached_figures("f", ("data", 1), lambda: draw(second), second) == [("a figure", second / "f.png")]
    assert (second / "f.png").read_bytes() == b"png of 1" and len(drawn) == 1
    cached_figures("f", ("data", 2), lambda: draw(second), second)
    assert (second / "f.png").read_bytes() == b"png of 2" and len(drawn) == 2
