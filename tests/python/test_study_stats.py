"""The optimizer study's statistics against values computed by hand on small made-up samples:
Mann-Whitney U and its exact p-value, Holm's correction, Vargha-Delaney A12, runtimes to a
target, the ECDF, the verdicts; and IPOP-CMA-ES spending exactly its budget."""

from __future__ import annotations

import numpy as np
import pytest

from pyquad.optim import CmaEs
from pyquad.results.optstudy import (
    Comparison,
    StudyRun,
    a12,
    analyse,
    best_at,
    ecdf,
    evals_to_target,
    holm,
    mann_whitney,
)


def test_mann_whitney_separated_samples():
    # No x exceeds any y: U = 0. Exact null distribution for 3 + 3: P(U = 0) = 1 / C(6, 3).
    u, p = mann_whitney([1, 2, 3], [4, 5, 6])
    assert u == 0
    assert p == pytest.approx(2 / 20)


def test_mann_whitney_interleaved_samples():
    # x > y for (3, 2), (5, 2), (5, 4): U = 3. The counts of U = 0..9 for 3 + 3 are
    # 1 1 2 3 3 3 3 2 1 1 (of 20), so P(U <= 3) = 7/20 and the two-sided p is 14/20.
    u, p = mann_whitney([1, 3, 5], [2, 4, 6])
    assert u == 3
    assert p == pytest.approx(14 / 20)


def test_a12_counts_lower_costs_and_half_ties():
    assert a12([1, 2, 3], [4, 5, 6]) == 1.0
    assert a12([4, 5, 6], [1, 2, 3]) == 0.0
    # x < y: (1,4) (1,6) (1,2)... : 6 of 9 pairs
    assert a12([1, 3, 5], [2, 4, 6]) == pytest.approx(6 / 9)
    # 1<2, 1<3, 2<3 and one tie (2, 2): (3 + 0.5) / 4
    assert a12([1, 2], [2, 3]) == pytest.approx(3.5 / 4)


def test_holm_step_down_by_hand():
    # sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> 0.06
    got = holm([0.01, 0.04, 0.03, 0.005])
    assert got == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])  # capped at 1, kept monotone
    assert holm([0.02]) == pytest.approx([0.02])


def test_holm_refuses_what_is_not_a_p_value():
    for bad in ([0.1, np.nan], [1.5], [-0.1]):
        with pytest.raises(ValueError, match="holm"):
            holm(bad)


def test_runtime_to_target_and_ecdf():
    evals, best = (10, 20, 30, 40), (5.0, 3.0, 3.0, 1.0)
    assert evals_to_target(evals, best, 3.0) == 20
    assert evals_to_target(evals, best, 4.0) == 20
    assert evals_to_target(evals, best, 1.0) == 40
    assert evals_to_target(evals, best, 0.5) is None
    grid = np.array([5, 10, 25, 40, 100])
    assert ecdf([10, 40, None, 20], grid) == pytest.approx([0, 0.25, 0.5, 0.75, 0.75])
    assert np.isnan(best_at(evals, best, grid)[0])
    assert best_at(evals, best, grid)[1:] == pytest.approx([5.0, 3.0, 1.0, 1.0])


def test_verdict_needs_the_corrected_p_and_the_direction():
    assert Comparison("a", "b", 0, 0.01, 0.04, 0.9).verdict == "a better"
    assert Comparison("a", "b", 0, 0.01, 0.04, 0.1).verdict == "b better"
    assert Comparison("a", "b", 0, 0.01, 0.06, 0.9).verdict == "no significant difference"


def _run(opt: str, seed: int, final: float) -> StudyRun:
    return StudyRun("bsc", opt, seed, final, 30, (10, 20, 30), (final * 3, final * 2, final))


def test_analyse_on_a_made_up_study():
    runs = [_run("a", s, 1.0 + s) for s in range(5)] + [_run("b", s, 10.0 + s) for s in range(5)]
    res = analyse(runs, {"budget": 30}, {})
    (cs,) = res.controllers
    assert cs.best_cost == 1.0
    sa, sb = cs.summaries
    assert (sa.median, sa.q25, sa.q75, sa.best, sa.worst) == (3.0, 2.0, 4.0, 1.0, 5.0)
    # f*(1+1) = 2: of a, the run ending at 1 (trace 3, 2, 1) reaches it after 20
    # evaluations, the one ending at 2 (6, 4, 2) after 30: median 25; no run of b does.
    assert sa.success[0] == pytest.approx(2 / 5) and sa.median_evals[0] == 25
    assert sb.success[0] == 0 and sb.median_evals[0] is None
    (c,) = cs.comparisons
    # 5 + 5 fully separated: U = 0, exact two-sided p = 2 / C(10, 5) = 2/252.
    assert c.u == 0 and c.p == pytest.approx(2 / 252) and c.a12 == 1.0
    assert c.verdict == "a better"
    q25, med, q75 = cs.convergence["a"]
    assert med[-1] == 3.0 and med[0] == 9.0  # the median run's trace: 9, 6, 3


def test_ipop_cma_spends_exactly_its_budget_and_grows_its_population():
    lo, hi = np.zeros(3), np.ones(3)
    opt = CmaEs(lo, hi, 10, seed=1, restart="ipop", max_evaluations=1037)
    sizes = []
    while (batch := opt.ask()) is not None:
        sizes.append(len(batch))
        opt.tell(np.zeros(len(batch)))  # flat fitness: pycma stops, IPOP restarts
    assert sum(sizes) == 1037
    assert opt.restarts >= 2
    grown = sorted(set(sizes[:-1]))
    assert grown[:3] == [10, 20, 40]  # popsize doubled at each restart


def test_default_cma_keeps_its_settings_and_population():
    opt = CmaEs(np.zeros(3), np.ones(3), 10, seed=1)
    assert opt.settings() == {"sigma0": 0.3, "space": "unit cube", "restart": "on pycma stop"}
    for _ in range(40):
        b = opt.ask()
        assert len(b) == 10
        opt.tell(np.zeros(10))
    assert opt.restarts >= 1
