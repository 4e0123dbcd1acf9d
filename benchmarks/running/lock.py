"""One writer per run directory.

The writer holds an OS lock (``flock``) on ``run.lock`` in the run directory until it
exits. The OS lets go of it when the process dies, even by ``kill -9``, so a lock
left by a dead process is taken over at once. The file names its owner (process id,
host, command) for the one-line error that a second writer gets; it is removed when
its owner exits normally.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import json
import os
import shlex
import socket
import sys
from pathlib import Path

from ocsuite.errors import InputError

LOCK_FILE = "run.lock"
_held: dict[Path, int] = {}  # run directory (resolved) -> descriptor of its locked file, in this process


def hold(directory: Path) -> None:
    """Lock ``directory`` (created if missing) for the rest of this process; refuse one
    that another process holds."""
    key = Path(directory).resolve()
    if key in _held:
        return
    key.mkdir(parents=True, exist_ok=True)
    path = key / LOCK_FILE
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = _owner(fd)
            os.close(fd)
            raise InputError(_busy(directory, owner)) from None
        with contextlib.suppress(FileNotFoundError):
            if _same_file(os.stat(path), os.fstat(fd)):
                break
        os.close(fd)  # its owner removed the file as it let go: lock the one there now
    os.ftruncate(fd, 0)
    os.write(fd, (json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "command": _command()}) + "\n").encode())
    _held[key] = fd


def check_free(directory: Path) -> None:
    """Refuse a run directory that another process is writing, without taking its lock."""
    if Path(directory).resolve() in _held:
        return
    try:
        fd = os.open(Path(directory) / LOCK_FILE, os.O_RDONLY)
    except OSError:
        return  # no lock file: nobody writes it
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise InputError(_busy(directory, _owner(fd))) from None
    finally:
        os.close(fd)


def release(directory: Path) -> None:
    """Let go of a run directory this process holds (else it is held until the process exits)."""
    fd = _held.pop(Path(directory).resolve(), None)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.unlink(Path(directory) / LOCK_FILE)  # before letting go, so that no one locks a removed file
        os.close(fd)


@atexit.register
def _release_all() -> None:
    for directory in list(_held):
        release(directory)


def _same_file(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _owner(fd: int) -> dict:
    try:
        owner = json.loads(os.pread(fd, 65536, 0))
    except (OSError, ValueError):
        return {}
    return owner if isinstance(owner, dict) else {}


def _busy(directory: Path, owner: dict) -> str:
    who = f"process {owner['pid']}" if "pid" in owner else "another process"
    if owner.get("host") not in (None, socket.gethostname()):
        who += f" on {owner['host']}"
    if owner.get("command"):
        who += f" ({owner['command']})"
    return f"run directory {directory} is being written by {who}; wait for it or stop it"


def _command() -> str:
    program = Path(sys.argv[0] if sys.argv and sys.argv[0] else "python")
    return shlex.join([program.parent.name if program.name == "__main__.py" else program.name, *sys.argv[1:]])
