"""Result types of the studies and the paper's values, shared by studies and renderers.

A study builds these; a renderer reads them. Neither imports the other through here, so
this package imports nothing above the engine face.
"""

from .maps import ControllerMap, MapAxis, MapResult
from .margins import BasePoint, Margin, MarginResult
from .montecarlo import MonteCarloResult, MonteCarloRow
from .paper import PAPER_ITSE, PAPER_TABLE, paper_verdict
from .reproduce import BUDGETS, Budget, ReproduceResult, TuneRecord, get_budget
from .scenario import RunRow, ScenarioResult

__all__ = [
    "BUDGETS",
    "BasePoint",
    "PAPER_ITSE",
    "PAPER_TABLE",
    "Budget",
    "ControllerMap",
    "MapAxis",
    "MapResult",
    "Margin",
    "MarginResult",
    "MonteCarloResult",
    "MonteCarloRow",
    "ReproduceResult",
    "RunRow",
    "ScenarioResult",
    "TuneRecord",
    "get_budget",
    "paper_verdict",
]
