"""What a readings folder holds and a rerun reuses, verified before it is used:

- ``OUT/readings/NAME/reading.json``: one reading's result, written with a SHA-256 digest
  (``pyquad.digests``). On a rerun it is reused only if its digest matches and every field
  checks out against the run's settings (the reading, laws, seeds, statuses, the agreement
  recomputed from the laws). One made with other settings is made again, and so is one
  that is unreadable, unsigned, edited or inconsistent: it is never reused, and the run's
  log names the file and the field that failed (``load_reading`` raises CheckpointError,
  ``readings_run`` logs it and makes the reading again).
- a law's tuned ``gains.json``: its gains must be the best gains of the tuning run's signed
  checkpoint, and its ITSE and status what those gains give when flown again in the tuning
  scenario (``pyquad.tuning.outputs.check_runs``, one run); an edited file is refused.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..digests import digest_problem, signed
from ..fileio import atomic_write_bytes, dumps_json
from ..gains import load_gains
from ..names import controller_label
from ..safe_read import MAX_GAINS_BYTES, MAX_RESULT_BYTES, read_json
from ..tuning.errors import CheckpointError
from .readings import Reading
from .readings_agreement import LawReading, ReadingResult

RESULT_FORMAT = "quadbench-reading"
RESULT_VERSION = 1
_KEYS = {"format", "version", "key", "result", "digest"}
_RESULT_KEYS = {"reading", "tuned_in", "wall_time", "laws", "agreement"}
_LAW_KEYS = {
    "controller", "tuned_itse", "tuned_status", "seeds", "robust_itse", "robust_status",
    "tune_wall_time", "gains_file",
}  # fmt: skip
_STATUS = ("ok", "diverged")
_REMAKE = "it is made again"


def _refuse(path: Path, field: str, value: Any, allowed: str) -> CheckpointError:
    text = repr(value)
    text = text if len(text) <= 60 else text[:57] + "..."
    return CheckpointError(
        f"{path}: reading refused (field {field}: {text} is not allowed; allowed: {allowed}); "
        f"{_REMAKE}"
    )


def save_reading(path: Path, key: dict[str, Any], result: ReadingResult) -> None:
    """``reading.json``, signed, written whole."""
    doc = {"format": RESULT_FORMAT, "version": RESULT_VERSION, "key": key}
    doc["result"] = result.as_dict()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(
        path, (dumps_json(signed(json.loads(dumps_json(doc))), indent=2) + "\n").encode()
    )


def load_reading(
    path: Path, key: dict[str, Any], reading: Reading, tuned_in: str
) -> ReadingResult | None:
    """``reading``'s earlier result in ``path`` if it was made with ``key`` (None if there
    is none, or it was made with other settings); CheckpointError if it cannot be trusted."""
    if not path.exists():
        return None
    try:  # a regular file (never a FIFO), its size, UTF-8, depth, strict JSON
        doc = read_json(path, what="reading result", max_bytes=MAX_RESULT_BYTES)
    except (OSError, ValueError) as exc:
        why = str(exc).removeprefix(f"{path}: ")
        raise CheckpointError(f"{path}: unreadable reading ({why}); {_REMAKE}") from None
    problem = digest_problem(doc)
    if problem is not None:
        raise CheckpointError(f"{path}: reading refused ({problem}); {_REMAKE}")
    if set(doc) != _KEYS or doc["format"] != RESULT_FORMAT or doc["version"] != RESULT_VERSION:
        raise _refuse(path, "format", doc.get("format"), f"{RESULT_FORMAT} version 1")
    if doc["key"] != json.loads(dumps_json(key)):
        return None  # made with other settings: made again
    return _checked(path, doc["result"], key, reading, tuned_in)


def _real(v: Any, allow_inf: bool = False) -> bool:
    if isinstance(v, str):
        return allow_inf and v == "inf"
    ok = isinstance(v, (int, float)) and not isinstance(v, bool)
    return ok and not math.isnan(v) and (allow_inf or math.isfinite(v)) and v >= 0


def _checked(
    path: Path, res: Any, key: dict[str, Any], expected: Reading, tuned_in: str
) -> ReadingResult:
    if not isinstance(res, dict) or set(res) != _RESULT_KEYS:
        raise _refuse(path, "result", res, f"an object of {sorted(_RESULT_KEYS)}")
    reading, want = res["reading"], json.loads(dumps_json(expected.as_dict()))
    if reading != want:
        raise _refuse(path, "result.reading", reading, f"the reading's definition {want}")
    if res["tuned_in"] != tuned_in:
        raise _refuse(path, "result.tuned_in", res["tuned_in"], repr(tuned_in))
    if not _real(res["wall_time"]):
        raise _refuse(path, "result.wall_time", res["wall_time"], "a number >= 0")
    laws = res["laws"]
    ctrls = key["controllers"]
    if not isinstance(laws, list) or len(laws) != len(ctrls):
        raise _refuse(path, "result.laws", laws, f"one entry for each of {ctrls}")
    parsed = tuple(
        _law(path, i, d, c, key["seeds"], tuned_in) for i, (d, c) in enumerate(zip(laws, ctrls))
    )
    result = ReadingResult(Reading(**reading), parsed, tuned_in, float(res["wall_time"]))
    want = json.loads(dumps_json(result.agreement.as_dict()))
    if res["agreement"] != want:
        raise _refuse(path, "result.agreement", res["agreement"], f"the laws' {want}")
    return result


def _law(path: Path, i: int, d: Any, ctrl: str, seeds: list, tuned_in: str) -> LawReading:
    where = f"result.laws[{i}]"
    if not isinstance(d, dict) or set(d) != _LAW_KEYS:
        raise _refuse(path, where, d, f"an object of {sorted(_LAW_KEYS)}")
    n = len(seeds)
    checks = (
        ("controller", d["controller"] == ctrl, repr(ctrl)),
        ("tuned_itse", _real(d["tuned_itse"], True), "a number >= 0"),
        ("tuned_status", d["tuned_status"] in _STATUS, " or ".join(_STATUS)),
        ("seeds", d["seeds"] == seeds, f"{seeds}"),
        (
            "robust_itse",
            isinstance(d["robust_itse"], list)
            and len(d["robust_itse"]) == n
            and all(_real(v, True) for v in d["robust_itse"]),
            f"{n} numbers >= 0",
        ),
        (
            "robust_status",
            isinstance(d["robust_status"], list)
            and len(d["robust_status"]) == n
            and all(s in _STATUS for s in d["robust_status"]),
            f"{n} of {', '.join(_STATUS)}",
        ),
        ("tune_wall_time", _real(d["tune_wall_time"]), "a number >= 0"),
    )
    for name, ok, allowed in checks:
        if not ok:
            raise _refuse(path, f"{where}.{name}", d[name], allowed)
    gfile = f"{tuned_in}/{controller_label(ctrl)}/gains.json"
    if d["gains_file"] != gfile:
        raise _refuse(path, f"{where}.gains_file", d["gains_file"], repr(gfile))
    return LawReading.from_dict(d)


def verified_gains(run_dir: Path, opts: Any, opt: Any) -> tuple[dict[str, Any], np.ndarray]:
    """The finished tuning run's gains.json (document, gains) after checking it against its
    checkpoint, whose state ``opt`` holds: the gains must be the checkpoint's best, the ITSE
    and status what those gains give in the tuning scenario. CheckpointError otherwise."""
    from ..tuning.outputs import check_runs

    gfile = run_dir / "gains.json"
    try:
        doc = read_json(gfile, what="tuned gains file", max_bytes=MAX_GAINS_BYTES)
        _, gains = load_gains(gfile, opts.controller)
    except (OSError, ValueError) as exc:
        why = str(exc).removeprefix(f"{gfile}: ")
        raise CheckpointError(f"{gfile}: unreadable gains file ({why})") from None
    if not np.array_equal(gains, opt.best_x):
        raise CheckpointError(
            f"{gfile}: gains refused: they are not the best gains of the run's checkpoint "
            f"(edited or damaged); delete the file and rerun with --resume to write it again"
        )
    check, _ = check_runs(opts, opt.best_x)
    for name, want in (("itse", check["cost"]), ("status", check["status"])):
        if doc.get(name) != want:
            raise CheckpointError(
                f"{gfile}: gains refused (field {name}: {doc.get(name)!r}; the gains give "
                f"{want!r}); delete the file and rerun with --resume to write it again"
            )
    return doc, gains
