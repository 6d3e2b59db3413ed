"""Levy-stable steps by Mantegna's algorithm (Mantegna 1994; Yang 2012, 2014 ch. 11)."""

from __future__ import annotations

import math

import numpy as np


def mantegna_sigma(lam: float = 1.5) -> float:
    """Standard deviation of the numerator U in s = U / |V|^(1/lam), V ~ N(0, 1).

    sigma_u = [Gamma(1+lam) sin(pi lam / 2) / (Gamma((1+lam)/2) lam 2^((lam-1)/2))]^(1/lam),
    so that s has the tail of a symmetric Levy-stable law of index lam (0.6966 for 1.5).
    """
    if not 0.0 < lam < 2.0:
        raise ValueError(f"lam: {lam!r} is not allowed; allowed: 0 < lam < 2")
    num = math.gamma(1.0 + lam) * math.sin(math.pi * lam / 2.0)
    den = math.gamma((1.0 + lam) / 2.0) * lam * 2.0 ** ((lam - 1.0) / 2.0)
    return (num / den) ** (1.0 / lam)


def levy_steps(rng: np.random.Generator, shape: tuple[int, ...], lam: float = 1.5) -> np.ndarray:
    """Heavy-tailed steps s = U / |V|^(1/lam): P(|s| > x) ~ C x^(-lam) for large x."""
    u = rng.standard_normal(shape) * mantegna_sigma(lam)
    v = rng.standard_normal(shape)
    # |V| = 0 exactly would give inf (and inf * 0 = nan in a step); floor it.
    return u / np.maximum(np.abs(v), 1e-300) ** (1.0 / lam)
