"""Optimizers in ask/tell form: the paper's FPA-GA and the baselines it is compared with."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Batch, NotResumableError, Optimizer
from .cma_es import CmaEs
from .differential_evolution import DifferentialEvolution
from .fpa_ga import FpaGa
from .levy import levy_steps, mantegna_sigma
from .random_search import RandomSearch

OPTIMIZERS: tuple[str, ...] = ("fpa-ga", "fpa", "ga", "cma", "de", "random")


def make_optimizer(
    name: str,
    lower: np.ndarray,
    upper: np.ndarray,
    population: int = 80,
    seed: int = 0,
    iterations: int = 1000,
    **settings: Any,
) -> Optimizer:
    """An optimizer by name. ``iterations`` matters only to DE (scipy runs its own loop);
    ``settings`` override an optimizer's defaults (e.g. ``switch_probability`` for fpa-ga)."""
    if name == "fpa-ga":
        return FpaGa(lower, upper, population, seed, **settings)
    if name == "fpa":
        return FpaGa(lower, upper, population, seed, use_ga=False, **settings)
    if name == "ga":
        return FpaGa(lower, upper, population, seed, use_fpa=False, **settings)
    if name == "cma":
        return CmaEs(lower, upper, population, seed, **settings)
    if name == "de":
        return DifferentialEvolution(
            lower, upper, population, seed, iterations=iterations, **settings
        )
    if name == "random":
        return RandomSearch(lower, upper, population, seed, **settings)
    raise ValueError(f"optimizer: unknown name {name!r}; allowed: {', '.join(OPTIMIZERS)}")


__all__ = [
    "OPTIMIZERS",
    "Batch",
    "CmaEs",
    "DifferentialEvolution",
    "FpaGa",
    "NotResumableError",
    "Optimizer",
    "RandomSearch",
    "levy_steps",
    "make_optimizer",
    "mantegna_sigma",
]
