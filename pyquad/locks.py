"""One writer per store: ``exclusive(path)`` holds an advisory lock (``fcntl.flock``,
exclusive, non-blocking) on the store itself - an optimizer-study database file, or the
folder a tuning, map, Pareto or readings run writes into - while a command writes it. A
second writer is refused at once with ``StoreBusy`` naming the store. The lock goes with
the process that holds it (the kernel releases it when the process ends, killed or not), so
a crash never leaves a store locked, and no lock file is left behind.

An SQLite database can be locked this way while SQLite holds its own (POSIX) locks on it:
on Linux ``flock`` and POSIX locks are independent, and the lock's descriptor is closed only
after the database's connection (closing a descriptor of a file drops the process's POSIX
locks on it).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Union

PathLike = Union[str, Path]


class StoreBusy(RuntimeError):
    """Another process is writing the same store; nothing was changed."""


@contextlib.contextmanager
def exclusive(store: PathLike, what: str) -> Iterator[None]:
    """Hold ``store``'s exclusive lock for the block: a directory (which must exist), or a
    file (created empty if missing, its parents too). StoreBusy, naming ``what``, at once if
    another process, or another ``exclusive`` of this one, holds it."""
    path = Path(store)
    if path.is_dir():
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StoreBusy(
                f"{what} is being written by another quadbench process; wait for it to "
                f"finish, or use another output (nothing was changed)"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
