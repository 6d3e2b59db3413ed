"""The map's checkpoint: ``map_checkpoint.json`` in the output directory, written whole
(atomically) after every block of rows (``maps.ROW_BLOCK``) of every controller, so
that ``--resume`` continues after the last finished row and gives the map an
uninterrupted run gives.

The document carries the run's settings (gains, base scenario, axes and their values,
seeds, run length), their SHA-256 and, last, the SHA-256 of the whole document: a resume
with other settings is refused naming the first that differs, an edited or cut file is
refused as corrupt. The worker count and the cluster are not settings: they do not change
a single value of the map.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..digests import DIGEST_FIELD, document_digest
from ..fileio import atomic_write_bytes, dumps_json, json_safe
from ..safe_read import MAX_CHECKPOINT_JSON_BYTES, read_json
from ..tuning.errors import CheckpointError

CHECKPOINT = "map_checkpoint.json"
FORMAT, VERSION = "quadbench-map-checkpoint", 1


def _short(v: Any, n: int = 60) -> str:
    text = json.dumps(v, sort_keys=True)
    return text if len(text) <= n else text[: n - 3] + "..."


class MapStore:
    """Refuses to overwrite a map, resumes one after matching its settings, saves rows."""

    def __init__(self, out_dir: Path | str, settings: dict[str, Any]) -> None:
        self.path = Path(out_dir) / CHECKPOINT
        self.settings = json_safe(settings)
        self.settings_digest = document_digest({"settings": self.settings})

    def start(self, resume: bool) -> dict[str, list[dict]]:
        """The rows done so far per controller: none for a fresh map (CheckpointError if a
        map is already here), the checkpoint's on ``resume`` (CheckpointError if absent,
        corrupt or made with other settings)."""
        if not resume:
            if self.path.exists():
                raise CheckpointError(
                    f"{self.path}: this directory already holds a map; pass --resume to "
                    "continue it, or use another --out"
                )
            return {}
        if not self.path.exists():
            raise CheckpointError(
                f"--resume: no {CHECKPOINT} in {self.path.parent}; run without --resume to start"
            )
        return self._load()

    def _load(self) -> dict[str, list[dict]]:
        try:  # a regular file (never a FIFO), its size, UTF-8, depth, strict JSON
            doc = read_json(self.path, what="map checkpoint", max_bytes=MAX_CHECKPOINT_JSON_BYTES)
        except ValueError as exc:
            why = str(exc).removeprefix(f"{self.path}: ")
            raise CheckpointError(
                f"{self.path}: unreadable checkpoint ({why}); use another --out"
            ) from None
        if (
            not isinstance(doc, dict)
            or doc.get("format") != FORMAT
            or doc.get("version") != VERSION
        ):
            raise CheckpointError(
                f"{self.path}: not a map checkpoint (format {FORMAT} version {VERSION})"
            )
        if doc.get(DIGEST_FIELD) != document_digest(doc):
            raise CheckpointError(
                f"{self.path}: corrupt checkpoint (its content does not match its digest: the "
                "file was edited or cut); use another --out"
            )
        if doc.get("settings_digest") != document_digest({"settings": doc.get("settings")}):
            raise CheckpointError(
                f"{self.path}: corrupt checkpoint (field settings does not match "
                "settings_digest); use another --out"
            )
        if doc.get("settings_digest") != self.settings_digest:
            saved = doc.get("settings", {})
            for k, v in self.settings.items():
                if saved.get(k) != v:
                    raise CheckpointError(
                        f"{self.path}: the map was made with {k}={_short(saved.get(k))}, this run "
                        f"asks for {k}={_short(v)}; resume with its settings, or use another --out"
                    )
            raise CheckpointError(
                f"{self.path}: the map was made with other settings; use another --out"
            )
        return self._checked_rows(doc.get("rows"))

    def _checked_rows(self, rows: Any) -> dict[str, list[dict]]:
        s = self.settings
        nx, ny = len(s["x"]["values"]), len(s["y"]["values"])
        ok = isinstance(rows, dict) and set(rows) <= set(s["controllers"])
        for done in rows.values() if ok else ():
            ok = ok and isinstance(done, list) and len(done) <= ny
            for r in done if ok else ():
                ok = ok and _row_ok(r, nx, len(s.get("seeds", ())))
        if not ok:
            raise CheckpointError(
                f"{self.path}: the checkpoint's rows do not fit its settings; use another --out"
            )
        return {c: list(v) for c, v in rows.items()}

    def save(self, rows: dict[str, list[dict]]) -> None:
        doc: dict[str, Any] = {
            "format": FORMAT,
            "version": VERSION,
            "settings": self.settings,
            "settings_digest": self.settings_digest,
            "rows": json_safe(rows),
        }
        doc[DIGEST_FIELD] = document_digest(doc)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.path, (dumps_json(doc) + "\n").encode())


def _row_ok(r: Any, nx: int, seeds: int) -> bool:
    """A saved row: ``nx`` cells, each ``stable`` (a boolean) with its worst ITSE (finite,
    >= 0) or unstable with none; at most ``nx`` x ``seeds`` runs flown."""
    if not (isinstance(r, dict) and set(r) == {"stable", "itse", "runs"}):
        return False
    runs, st, itse = r["runs"], r["stable"], r["itse"]
    if not (isinstance(runs, int) and not isinstance(runs, bool) and 0 <= runs <= nx * seeds):
        return False
    if not (isinstance(st, list) and isinstance(itse, list) and len(st) == len(itse) == nx):
        return False
    return all(isinstance(b, bool) for b in st) and all(
        (v is None) if not b else (
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
        )
        for b, v in zip(st, itse)
    )  # fmt: skip
