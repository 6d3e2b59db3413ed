"""The one digest scheme of every store the project writes and later reuses (the tuning and
Pareto checkpoints, the map checkpoint, a readings folder's ``reading.json``, the rows of an
optimizer-study database): the SHA-256 of a document's canonical JSON (sorted keys, compact
separators, ASCII), stored in the document's last field, ``digest``, and checked before the
document is used. A document whose digest is missing or does not match was written by an
older quadbench, edited or damaged; its reader refuses it with its own error.

The digest catches any change to what it covers; it is no signature (anyone can recompute
it), so every reader also validates each field for type, range and consistency.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

DIGEST_FIELD = "digest"


def value_digest(value: Any) -> str:
    """SHA-256 of the canonical JSON of ``value`` (sorted keys, compact, ASCII)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def document_digest(doc: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``doc`` without its digest field."""
    return value_digest({k: v for k, v in doc.items() if k != DIGEST_FIELD})


def signed(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` (any earlier digest dropped) with its digest as the last field."""
    out = {k: v for k, v in doc.items() if k != DIGEST_FIELD}
    out[DIGEST_FIELD] = document_digest(out)
    return out


def digest_problem(doc: Any) -> str | None:
    """None if ``doc`` is a JSON object whose digest field matches its content; otherwise
    what is wrong, for the reader's error: "it has no digest" or "its content does not match
    its digest"."""
    if not isinstance(doc, dict) or DIGEST_FIELD not in doc:
        return "it has no digest"
    if not isinstance(doc[DIGEST_FIELD], str) or doc[DIGEST_FIELD] != document_digest(doc):
        return "its content does not match its digest: edited or damaged"
    return None
