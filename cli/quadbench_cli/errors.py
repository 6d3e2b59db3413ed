"""How an error reaches the user: one or two lines naming what is wrong and what is allowed,
exit status 2 for a usage error (a bad option, an output that cannot be written, a
controller that cannot be loaded) and 1 for a run that failed (a full disk, a worker that
died, a refused checkpoint, a controller that failed while flying: ControllerError from its
constructor or update, whatever the command). ``quadbench --debug`` shows the traceback instead."""

from __future__ import annotations

import errno

import click

from pyquad.fileio import OutputPathError
from pyquad.parallel import WorkerError
from pyquad.tuning import TuningError
from pyquad.tuning.errors import CheckpointError

MAX_LINES = 2


class BadUsage(click.ClickException):
    """A usage error found once the options are parsed (a value the engine refuses, an
    output that cannot be written): exit status 2, the message alone."""

    exit_code = 2


def short(text: str, lines: int = MAX_LINES) -> str:
    """``text`` cut to its first ``lines`` non-empty lines."""
    kept = [line for line in str(text).splitlines() if line.strip()][:lines]
    return "\n".join(kept) if kept else "(no message)"


WRITE_ERRORS = frozenset(
    {errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EFBIG}
)


def os_message(exc: OSError) -> str:
    what = exc.strerror or str(exc)
    where = f" {exc.filename}" if exc.filename else ""
    verb = "cannot write" if exc.errno in WRITE_ERRORS else "file error on"
    return f"{verb}{where}: {what}"


def with_resume_hint(msg: str, exc: Exception) -> str:
    """``msg`` and, if the tuner attached one, the command that resumes its checkpoint."""
    again = getattr(exc, "resume_command", None)
    if again:
        msg += f"\nthe checkpoint of the last completed generation is valid; resume with: {again}"
    return msg


def worker_message(exc: WorkerError) -> str:
    return with_resume_hint(short(str(exc), 1), exc)


def usage_error(exc: ValueError, text: str | None = None) -> click.ClickException:
    """What a command raises for a ValueError out of its study: a usage error (status 2,
    ``text`` or the message), except a ControllerError - a law that failed while flying,
    status 1 in every command."""
    from pyquad.controllers import ControllerError

    if isinstance(exc, ControllerError):
        return to_click(exc)
    return click.UsageError(str(exc) if text is None else text)


def to_click(exc: Exception) -> click.ClickException:
    """The click exception (and so the exit status and message) for ``exc``."""
    if isinstance(exc, CheckpointError):
        return click.ClickException(short(str(exc)))
    if isinstance(exc, (TuningError, OutputPathError)):
        return BadUsage(short(str(exc)))
    if isinstance(exc, WorkerError):
        return click.ClickException(worker_message(exc))
    if isinstance(exc, OSError):
        return click.ClickException(with_resume_hint(os_message(exc), exc))
    from pyquad.controllers import ControllerError

    if isinstance(exc, ControllerError):  # a law that failed while flying, in any command
        return click.ClickException(with_resume_hint(short(str(exc), 1), exc))
    what = type(exc).__name__ + (f": {short(str(exc), 1)}" if str(exc).strip() else "")
    return click.ClickException(f"the run failed: {what}")
