"""The paper's own numbers: Table 3 and Table 4 ITSE, and how a table cites them."""

from __future__ import annotations

import math

#: The paper's ITSE, Table 3 (nominal) and Table 4 (robust); None where it reports "unstable".
PAPER_ITSE: dict[str, dict[str, float | None]] = {
    "nominal": {"pid": 0.1564, "bsc": 0.1253, "ibsc": 0.1355, "smc": 0.6579, "ismc": 0.2896},
    "robust": {"pid": None, "bsc": 0.5262, "ibsc": None, "smc": 6.9857, "ismc": None},
}
PAPER_TABLE: dict[str, str] = {"nominal": "Table 3", "robust": "Table 4"}


def paper_verdict(scenario: str, controller: str) -> str:
    """The paper's entry as a table reads it: "0.1253", "unstable", or "-" if it has none."""
    value = PAPER_ITSE.get(scenario, {}).get(controller, math.nan)
    if value is None:
        return "unstable"
    return "-" if math.isnan(value) else f"{value:.4f}"
