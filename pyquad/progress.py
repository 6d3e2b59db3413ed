"""The progress bar of every long command: tqdm on stderr, shown only when asked for and
stderr is a terminal (so logs and pipes get no control characters)."""

from __future__ import annotations

import sys
from typing import Any


def progress_bar(total: int, desc: str, unit: str, enabled: bool, initial: int = 0) -> Any:
    """A tqdm bar of ``total`` ``unit``s, ``initial`` of them done (a resumed run)."""
    from tqdm import tqdm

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
