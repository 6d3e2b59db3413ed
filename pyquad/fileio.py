"""Files written whole or not at all, output paths checked before anything runs, and JSON
that is always valid.

- ``atomic_write_bytes``: a temporary file beside the target, then ``os.replace``; the
  temporary file is removed if anything fails.
- ``staged_directory``: several files written into a hidden directory inside ``out``, then
  each renamed into place; any failure before the renames removes the staging directory
  and leaves every earlier file as it was.
- ``check_output_dir`` and ``check_plot_path``: ``OutputPathError`` (naming the option) for
  an output that cannot be written - under a file, on a read-only filesystem, a plot
  suffix matplotlib cannot write - before any work is done.
- ``remove_leftovers``: what a process killed mid-write (SIGKILL, power loss) left behind -
  a ``.NAME.PID.tmp`` file or a ``.staging-PID`` directory whose PID is no running
  process - removed at the start of the next write into the same directory.
- ``json_safe`` and ``dumps_json``: JSON without NaN or Infinity (written as strings).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Union

import numpy as np

PathLike = Union[str, Path]


class OutputPathError(ValueError):
    """An output path that cannot be written; the message names the option and the path."""


def _temporary_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


STAGING_PREFIX = ".staging-"
# Exactly the names this module gives its temporary files and staging directories.
_TEMPORARY_FILE = re.compile(r"\.(?:.+)\.([0-9]+)\.tmp")
_STAGING_DIR = re.compile(re.escape(STAGING_PREFIX) + r"([0-9]+)")
_MAX_PID = 2**31 - 1


def _running(pid: int) -> bool:
    """Whether a process ``pid`` exists (running, stopped or a zombie not yet reaped)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        return True
    except OSError:  # cannot tell: keep what it may be writing
        return True
    return True


def remove_leftovers(directory: PathLike) -> list[Path]:
    """Removes from ``directory`` (not below it) the temporary files (``.NAME.PID.tmp``,
    regular files) and staging directories (``.staging-PID``) that ``atomic_write_bytes``
    and ``staged_directory`` name, whose PID is not a running process: what a writer killed
    mid-write left behind. Anything else, and anything of a live process, is left alone;
    errors (a file removed meanwhile, permissions) are ignored. Returns what was removed.

    A PID is only checked on this machine: a directory shared over a network with writers
    on other machines could lose another machine's file in progress."""
    removed: list[Path] = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        if not name.startswith("."):
            continue
        try:
            staging = _STAGING_DIR.fullmatch(name)
            temporary = None if staging else _TEMPORARY_FILE.fullmatch(name)
            match = staging or temporary
            if match is None:
                continue
            pid = int(match.group(1))
            if not 0 < pid <= _MAX_PID or _running(pid):
                continue
            if staging is not None and entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path)
            elif temporary is not None and entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
            else:
                continue
        except OSError:
            continue
        removed.append(Path(entry.path))
    return removed


def atomic_write_bytes(path: PathLike, data: bytes) -> Path:
    """Replace ``path`` by ``data`` atomically: readers see the old file or the new one."""
    p = Path(path)
    remove_leftovers(p.parent)
    tmp = _temporary_name(p)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, p)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None:
            raise OSError(exc.errno, exc.strerror or str(exc), str(p)) from exc  # name it
        raise
    return p


@contextlib.contextmanager
def staged_directory(out: PathLike) -> Iterator[Path]:
    """A directory to write a set of outputs into; on a clean exit each file is renamed to
    the same relative name under ``out`` (subdirectories created), on any failure the
    staging directory is removed and ``out`` keeps its earlier files."""
    final = Path(out)
    final.mkdir(parents=True, exist_ok=True)
    remove_leftovers(final)
    stage = final / f"{STAGING_PREFIX}{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    try:
        stage.mkdir()
        try:
            yield stage
        except OSError as exc:
            name = Path(exc.filename) if isinstance(exc.filename, str) else None
            if name is None or not name.is_relative_to(stage):
                raise
            # Name the file the user asked for, not its staged copy.
            raise OSError(exc.errno, exc.strerror, str(final / name.relative_to(stage))) from exc
        files = sorted(p for p in stage.rglob("*") if p.is_file())
        for p in files:
            (final / p.relative_to(stage)).parent.mkdir(parents=True, exist_ok=True)
        for p in files:
            os.replace(p, final / p.relative_to(stage))
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def moved(paths: list[Path], stage: Path, out: PathLike) -> list[Path]:
    """The final names under ``out`` of files written into ``stage``."""
    return [Path(out) / Path(p).relative_to(stage) for p in paths]


def _first_existing(p: Path) -> Path:
    probe = p
    while not os.path.lexists(probe) and probe != probe.parent:
        probe = probe.parent
    return probe


_DIR_ALLOWED = "a directory that exists or can be created, on a writable filesystem"


def _check_on_the_way(p: Path, option: str, allowed: str, leaf_is_file: bool) -> None:
    probe = _first_existing(p)
    if os.path.lexists(probe) and not probe.is_dir() and not (leaf_is_file and probe == p):
        where = "is a file" if probe == p else f"is under {probe}, which is a file"
        raise OutputPathError(f"{option}: {p} {where}; allowed: {allowed}")
    target = probe.parent if probe == p and leaf_is_file else probe
    target = target if str(target) else Path(".")
    if not os.access(target, os.W_OK | os.X_OK):
        raise OutputPathError(
            f"{option}: cannot create or write {p}: {target} is not writable (read-only "
            f"filesystem or permissions); allowed: {allowed}"
        )


def check_output_dir(path: PathLike, option: str = "--out") -> Path:
    """``path`` as a Path if it is a directory that exists or can be created and written:
    OutputPathError naming ``option`` if it or a parent is a file, or the first existing
    directory on its way is not writable (read-only filesystem, permissions). Writes
    nothing."""
    p = Path(path)
    _check_on_the_way(p, option, _DIR_ALLOWED, leaf_is_file=False)
    return p


# Formats every matplotlib install can write without extra programs (pgf needs LaTeX).
_PLOT_FORMATS_EXCLUDED = frozenset({"pgf"})


def plot_formats() -> tuple[str, ...]:
    """The file suffixes (without the dot) a figure can be saved as."""
    from matplotlib.backend_bases import FigureCanvasBase

    kinds = FigureCanvasBase.get_supported_filetypes()
    return tuple(sorted(k for k in kinds if k not in _PLOT_FORMATS_EXCLUDED))


def check_plot_path(path: PathLike, option: str = "--plot") -> Path:
    """``path`` if a figure can be saved there: a suffix matplotlib writes, not a
    directory, in a directory ``check_output_dir`` accepts; OutputPathError otherwise."""
    p = Path(path)
    kinds = plot_formats()
    suffix = p.suffix.lower().lstrip(".")
    if suffix not in kinds:
        what = f"suffix {p.suffix!r}" if p.suffix else "no suffix"
        raise OutputPathError(
            f"{option}: {p} has {what}; allowed: a file ending in "
            + ", ".join(f".{k}" for k in kinds)
        )
    if p.is_dir():
        raise OutputPathError(f"{option}: {p} is a directory; allowed: a file name")
    _check_on_the_way(p, option, "a file name in a directory that can be written", True)
    return p


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float as a string ("inf", "-inf", "nan"), numpy
    scalars and arrays as Python numbers and lists, tuples as lists."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        return json_safe(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def dumps_json(value: Any, **kw: Any) -> str:
    """Strict JSON of ``value`` after ``json_safe`` (never NaN or Infinity)."""
    return json.dumps(json_safe(value), allow_nan=False, **kw)
