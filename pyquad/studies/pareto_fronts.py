"""``quadbench pareto --ctrl all``: every controller's front on one scenario, the overlay
figure and the best ITSE each law reaches within effort budgets (docs/pareto.md)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..names import check_controllers
from ..results.pareto import DEFAULT_TW_BUDGETS, FrontsResult, ParetoFront, parse_budgets
from ..tuning.errors import CheckpointError, TuningError
from . import pareto_store as store
from .pareto import ParetoOptions, pareto, scenario_label


def _budgets(value: Any, effort: str) -> tuple[float, ...]:
    if value is None:
        if effort != "peak_tw":
            return (math.inf,)
        return DEFAULT_TW_BUDGETS
    try:
        return parse_budgets(value)
    except ValueError as exc:
        raise TuningError(str(exc)) from None


def fronts(
    controllers: Sequence[Any],
    *,
    budgets: Any = None,
    out_dir: str | Path = "runs/pareto",
    resume: bool = False,
    write: bool = True,
    figures: bool = True,
    on_front: Callable[[ParetoFront], None] | None = None,
    **options: Any,
) -> FrontsResult:
    """Each controller's front (``pareto``'s options), one after the other, then the
    table of ``budgets`` (text "1.5,2,3,4,inf" or numbers; default those for peak_tw, else
    unlimited only) and the overlay in ``out_dir/<scenario>/``. Every option and every
    checkpoint is checked before the first run. With ``resume`` a controller whose run
    exists continues it (a finished one is only read back) and the others start."""
    try:
        ctrls = check_controllers(controllers)
    except ValueError as exc:
        raise TuningError(str(exc)) from None
    if not ctrls:
        raise TuningError("controllers: none given; allowed: one or more controller names")
    table_budgets = _budgets(budgets, options.get("effort", "peak_tw"))
    opts = [ParetoOptions.build(c, out_dir=out_dir, **options) for c in ctrls]
    started = [store.holds_a_run(o.run_dir) for o in opts]
    if not resume and any(started):
        done = [o.run_dir for o, s in zip(opts, started) if s]
        raise CheckpointError(
            f"{done[0]} already holds a Pareto run; pass --resume to continue, or choose "
            f"another --out (nothing was overwritten)"
        )
    result = []
    for c, again in zip(ctrls, started):
        front = pareto(c, out_dir=out_dir, resume=again, write=write, figures=figures, **options)
        if on_front is not None:
            on_front(front)
        result.append(front)
    out = FrontsResult(tuple(result), table_budgets)
    if write:
        from ..render.pareto_tables import write_fronts

        write_fronts(out, Path(out_dir) / scenario_label(opts[0].scenario), figures=figures)
    return out
