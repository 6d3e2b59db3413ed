import contextlib
import os
import signal
from collections.abc import Iterator

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser):
    parser.addoption(
        "--random-cases",
        type=int,
        default=20,
        help="size of randomised engine checks (larger for a longer, deeper run)",
    )


@pytest.fixture
def random_cases(request) -> int:
    return request.config.getoption("--random-cases")


@contextlib.contextmanager
def deadline(seconds: int = 30) -> Iterator[None]:
    """Fail (TimeoutError) instead of hanging if the block blocks, on a FIFO say."""

    def fire(*_):
        raise TimeoutError(f"blocked for {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# --- the fault-injection tally (test_fault_injection.py) ------------------------------------

FAULT_TALLY: dict[str, dict[str, int]] = {}


def record_fault(kind: str, outcome: str) -> None:
    """Count one injected fault of ``kind`` by its outcome ("clean error", "identical
    resume", ...); the counts are printed at the end of the test session."""
    FAULT_TALLY.setdefault(kind, {}).setdefault(outcome, 0)
    FAULT_TALLY[kind][outcome] += 1


def pytest_terminal_summary(terminalreporter):
    if not FAULT_TALLY:
        return
    tr = terminalreporter
    tr.section("fault injection")
    total = handled = forged = 0
    for kind in sorted(FAULT_TALLY):
        counts = FAULT_TALLY[kind]
        n = sum(counts.values())
        total += n
        handled += counts.get("clean error", 0) + counts.get("identical resume", 0)
        forged += sum(v for k, v in counts.items() if k.startswith("different resume"))
        detail = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        tr.write_line(f"{kind}: {n} tried ({detail})")
    tr.write_line(
        f"all: {total} distinct bad inputs and faults; {handled} gave a clean error or an "
        f"identical resume; {forged} re-signed forgeries of unverifiable fields resumed "
        f"differently"
    )
