"""The peak resident memory of the process over one case (``Row.peak_rss_mb``), in MiB.

On Linux the peak (``VmHWM`` in ``/proc/self/status``) is reset to the current resident
size before the case by writing ``5`` to ``/proc/self/clear_refs``, and read after it: the
peak over the case alone (with whatever the process already held, its interpreter, the
libraries and the solvers and formulations it keeps). Where that file is not writable or
``/proc`` is absent (macOS, a locked-down container), the peak cannot be reset and the value
is the process's lifetime peak, ``getrusage(RUSAGE_SELF).ru_maxrss`` (kilobytes on Linux,
bytes on macOS). Both are cheap (a write and a read of a small file) and happen outside
any timed solve.
"""

from __future__ import annotations

import sys
from pathlib import Path

CLEAR_REFS = Path("/proc/self/clear_refs")
STATUS = Path("/proc/self/status")
RESET_PEAK = "5"  # clear_refs: reset the peak resident set size to the current one (Linux 4.0 and later)


def reset_peak() -> bool:
    """Reset the process's peak resident size to its current size; False where it cannot be reset."""
    try:
        with CLEAR_REFS.open("w") as fh:
            fh.write(RESET_PEAK)
    except OSError:
        return False
    return True


def _vm_hwm_kib() -> int | None:
    try:
        text = STATUS.read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("VmHWM:"):
            parts = line.split()
            return int(parts[1]) if len(parts) >= 2 and parts[1].isdigit() else None
    return None


def _lifetime_peak_mib() -> float | None:
    try:
        import resource
    except ImportError:  # not a Unix
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if peak <= 0:
        return None
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10


def peak_rss_mib(was_reset: bool) -> float | None:
    """The process's peak resident size in MiB: since the last :func:`reset_peak` where it
    succeeded (``was_reset``), else over the process's life; None where neither is known."""
    if was_reset:
        kib = _vm_hwm_kib()
        if kib:
            return kib / 2**10
    return _lifetime_peak_mib()
