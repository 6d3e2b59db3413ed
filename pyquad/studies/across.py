"""The shipped gains across the shipped scenarios: how each law fares beyond the paper's two."""

from __future__ import annotations

from collections.abc import Sequence

from ..engine import SCENARIOS
from ..gains_sets import GainsSet
from ..render.tables import Table, controller_cell
from ..results import ScenarioResult
from .paper_tables import run_scenario


def across_scenarios(
    gains_set: GainsSet, scenarios: Sequence[str] = SCENARIOS
) -> dict[str, ScenarioResult]:
    """Every controller of ``gains_set`` once in each scenario (each file's own run length)."""
    return {name: run_scenario(gains_set, name) for name in scenarios}


def across_table(results: dict[str, ScenarioResult]) -> Table:
    """One row per controller, one column per scenario: the ITSE, or how the run failed."""
    names = list(results)
    controllers = [r.controller for r in next(iter(results.values())).rows]
    rows, raw = [], []
    for c in controllers:
        cells, values = [controller_cell(c)], [c]
        for name in names:
            r = results[name].row(c)
            cells.append(r.verdict)
            values += [r.itse, r.status, r.t_end]
        rows.append(tuple(cells))
        raw.append(tuple(values))
    csv_columns = ("controller",) + tuple(
        f"{n}_{k}" for n in names for k in ("itse", "status", "t_end")
    )
    return Table(
        "The shipped tuned gains (paper budget, nominal scenario) in every shipped scenario: "
        "ITSE, or when and why the run diverged",
        ("Controller", *names),
        tuple(rows),
        csv_columns,
        tuple(raw),
        ("quadbench scenarios lists what each scenario is; docs/scenarios.md the values.",),
        label="tab:scenarios",
    )
