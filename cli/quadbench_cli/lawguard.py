"""A Python law is the user's code run inside quadbench. What the command line does so
that, whatever the law does, a command ends with a message and its exit status:

- ``supervise(label)``: the first time a command names a Python law (``--ctrl FILE.py:CLASS``,
  or a C++ plugin's, ``FILE.so:NAME``),
  the process forks. The child runs the command, with ``faulthandler`` on (in the pool
  workers it spawns too, through ``PYTHONFAULTHANDLER``); the parent only
  waits and passes on the child's exit status. A child that ends without finishing the
  command - ``os._exit`` in the law, a crash (SIGSEGV, SIGABRT), a kill - is reported by the
  parent in one or two lines, exit status 1. A fork costs 6 to 10 ms (measured). Only the
  ``quadbench`` command itself forks (``main.main`` calls ``enable``): ``cli`` called from
  Python - click's test runner, a script, a test session - never does, since its child
  would go on running the caller's own program. Nothing forks without a Python law, where
  ``fork`` is missing, or when stdout or stderr is not a file.
- ``law_output_to_stderr()``: while a command prints machine-readable output (``--json``),
  what a law prints - ``print``, ``sys.stdout``, ``os.write(1, ...)``, C code writing to
  file descriptor 1 - goes to stderr, so stdout is exactly the JSON.
"""

from __future__ import annotations

import atexit
import contextlib
import faulthandler
import math
import os
import signal
import sys
import time
from collections.abc import Iterator
from typing import Any

#: Signals after which faulthandler has printed the Python stack of the crash.
_CRASHES = frozenset({signal.SIGSEGV, signal.SIGBUS, signal.SIGFPE, signal.SIGABRT, signal.SIGILL})
_supervised = False
_enabled = False


def enable() -> None:
    """Let ``supervise`` fork: the process is the ``quadbench`` command, nothing else."""
    global _enabled
    _enabled = True


def _real_stdio() -> bool:
    try:
        sys.stdout.fileno()
        sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        return False
    return True


def supervise(label: str, kind: str = "Python law") -> None:
    """Fork once (see the module's text); returns in the child, never in the parent.
    ``kind`` names the law in the parent's message ("Python law", "C++ plugin law")."""
    global _supervised
    if not _enabled or _supervised or not hasattr(os, "fork") or not _real_stdio():
        return
    _supervised = True
    sys.stdout.flush()
    sys.stderr.flush()
    done_r, done_w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child runs the command; it says so when it ends normally
        os.close(done_r)
        faulthandler.enable(file=sys.stderr)
        os.environ["PYTHONFAULTHANDLER"] = "1"  # and in the pool workers it spawns
        atexit.register(os.write, done_w, b"1")
        signal.signal(signal.SIGINT, _one_interrupt_per_press)
        # Python restores SIG_DFL as it shuts down: a relayed SIGINT arriving then would
        # kill the child after it reported the first one.
        atexit.register(signal.signal, signal.SIGINT, signal.SIG_IGN)
        return
    os.close(done_w)
    os._exit(_wait(pid, done_r, label, kind))


_last_interrupt = [-math.inf]


def _one_interrupt_per_press(signum: int, frame: Any) -> None:
    """The child's SIGINT handler: KeyboardInterrupt, but once for two signals within half
    a second - a ``kill`` of the whole process group reaches the child directly and again
    through the parent, which cannot tell it from a ``kill`` of its own pid."""
    now = time.monotonic()
    if now - _last_interrupt[0] < 0.5:
        return
    _last_interrupt[0] = now
    raise KeyboardInterrupt


def _wait(pid: int, done_r: int, label: str, kind: str) -> int:
    """The parent: the child's exit status, or 1 with a message if it did not finish."""
    status = _relay_signals_until_exit(pid)
    os.set_blocking(done_r, False)
    try:
        finished = os.read(done_r, 1) == b"1"
    except BlockingIOError:  # a grandchild still holds the pipe open: not finished
        finished = False
    code = os.waitstatus_to_exitcode(status)
    if finished and code >= 0:
        return code
    if -code in (signal.SIGTERM, signal.SIGHUP):  # killed from outside: end the same way
        signal.signal(-code, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {-code})
        os.kill(os.getpid(), -code)
    sys.stderr.write(f"Error: {abrupt_end_message(label, code, kind)}\n")
    sys.stderr.flush()
    return 1


def _relay_signals_until_exit(pid: int) -> int:
    """Wait for the child, passing on SIGINT and SIGTERM sent to this process by another
    (``kill``): the child reports them (exit 130, checkpoints). A SIGINT from the terminal
    (Ctrl-C, ``si_code`` SI_KERNEL) went to the child as well, so it is not sent twice."""
    relayed = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    signal.pthread_sigmask(signal.SIG_BLOCK, relayed | {signal.SIGCHLD})
    while True:
        got, status = os.waitpid(pid, os.WNOHANG)
        if got:
            return status
        info = signal.sigtimedwait(relayed | {signal.SIGCHLD}, 1.0)
        if info is None or info.si_signo == signal.SIGCHLD:
            continue
        if info.si_signo == signal.SIGINT and info.si_code > 0:  # from the terminal
            continue
        os.kill(pid, info.si_signo)


def abrupt_end_message(label: str, code: int, kind: str = "Python law") -> str:
    """What the parent says of a child that ended with ``code`` (negative: killed by
    signal -code) before the command finished."""
    who = f"the process flying the {kind} {label!r}"
    if code < 0:
        sig = signal.Signals(-code)
        text = signal.strsignal(sig) or sig.name
        hint = " (faulthandler's report of where is above)" if sig in _CRASHES else ""
        return f"{who} was killed by {sig.name} ({text}){hint}; the command did not finish"
    return (
        f"{who} ended abruptly with exit status {code} (os._exit, or exit() in C code) "
        "before the command finished; nothing after that point was done"
    )


@contextlib.contextmanager
def law_output_to_stderr(active: bool = True) -> Iterator[None]:
    """While active, stdout (Python's and, when it is a real file, descriptor 1) goes to
    stderr; restored on exit."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = None
    if _real_stdio():
        saved = os.dup(sys.stdout.fileno())
        os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stderr.flush()
        if saved is not None:
            sys.stdout.flush()
            os.dup2(saved, sys.stdout.fileno())
            os.close(saved)
