"""The progress bar of every long command: tqdm on stderr, shown only when asked for and
stderr is a terminal (so logs and pipes get no control characters)."""

from __future__ import annotations

import sys
from typing import Any


def progress_bar(total: int, desc: str, unit: str, enabled: bool, initial: int = 0) -> Any:
    """A tqdm bar of ``total`` ``unit``s, ``initial`` of them done (a resumed run)."""
    import threading

    from tqdm import tqdm

    # tqdm's default lock includes a multiprocessing lock, a semaphore the resource tracker
    # reports as leaked when a pool worker that made a bar is killed (Ctrl-C on a study);
    # our bars are each drawn by one process, so a thread lock is all they need.
    if not isinstance(getattr(tqdm, "_lock", None), type(threading.RLock())):
        tqdm.set_lock(threading.RLock())

    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        disable=not (enabled and sys.stderr.isatty()),
        dynamic_ncols=True,
        leave=True,
    )
