"""The optimizers on analytic functions, through the same ask/tell the tuner uses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pyquad.optim import (
    OPTIMIZERS,
    FpaGa,
    NotResumableError,
    levy_steps,
    make_optimizer,
    mantegna_sigma,
)


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum((x - 0.7) ** 2, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def run(opt, f, generations: int, check=None) -> list[float]:
    best = []
    for _ in range(generations):
        batch = opt.ask()
        if batch is None:
            break
        if check is not None:
            check(batch)
        opt.tell(f(batch.x))
        best.append(opt.best_cost)
    close = getattr(opt, "close", None)
    if close is not None:
        close()
    return best


LO, HI = np.full(8, -5.0), np.full(8, 5.0)


@pytest.mark.parametrize("name", OPTIMIZERS)
def test_every_optimizer_improves_on_the_sphere(name):
    opt = make_optimizer(name, LO, HI, population=20, seed=3, iterations=60)
    best = run(opt, sphere, 61)
    assert len(best) == 61
    assert np.all(np.diff(best) <= 0), "the best cost never gets worse"
    # Much better than the initial population, and (except random) near the optimum.
    assert best[-1] < 0.5 * best[0], (best[0], best[-1])
    if name != "random":
        assert best[-1] < 0.03 * best[0], (best[0], best[-1])


def test_fpa_ga_on_rosenbrock_improves_and_beats_random_search():
    lo, hi = np.full(6, -2.0), np.full(6, 2.0)
    fpa = run(FpaGa(lo, hi, 30, seed=1), rosenbrock, 151)
    rnd = run(make_optimizer("random", lo, hi, 30, seed=1), rosenbrock, 151)
    assert fpa[-1] < 0.01 * fpa[0]
    assert fpa[-1] < rnd[-1], (fpa[-1], rnd[-1])


@pytest.mark.parametrize("name", OPTIMIZERS)
def test_bounds_are_always_respected(name):
    # The optimum lies outside the box, so every optimizer presses against the bounds.
    lo, hi = np.array([0.0, -1.0, 10.0, 2.0]), np.array([1.0, 0.0, 100.0, 2.5])

    def f(x):
        return np.sum((x - np.array([5.0, -9.0, 1000.0, -3.0])) ** 2, axis=1)

    def check(batch):
        assert np.all(batch.x >= lo) and np.all(batch.x <= hi)
        assert np.all(np.isfinite(batch.x))

    opt = make_optimizer(name, lo, hi, population=12, seed=0, iterations=40)
    run(opt, f, 41, check)


def test_mantegna_levy_step_has_the_stable_law_tail():
    # For s = U / |V|^(1/lam), U ~ N(0, sigma^2), V ~ N(0, 1):
    # P(|s| > x) = P(|V| < (|U|/x)^lam) ~ 2 phi(0) x^-lam E|U|^lam for large x, with
    # E|U|^lam = sigma^lam 2^(lam/2) Gamma((lam+1)/2) / sqrt(pi).
    lam, n = 1.5, 2_000_000
    s = levy_steps(np.random.default_rng(7), (n,), lam)
    sigma = mantegna_sigma(lam)
    moment = sigma**lam * 2 ** (lam / 2) * math.gamma((lam + 1) / 2) / math.sqrt(math.pi)
    for x in (30.0, 100.0):
        predicted = 2.0 / math.sqrt(2.0 * math.pi) * x**-lam * moment
        observed = np.mean(np.abs(s) > x)
        stderr = math.sqrt(predicted / n)
        assert abs(observed - predicted) < 4 * stderr + 0.02 * predicted, (x, observed, predicted)
    # Tail index from the ratio of the two tail probabilities: (100/30)^lam.
    ratio = np.mean(np.abs(s) > 30.0) / np.mean(np.abs(s) > 100.0)
    assert ratio == pytest.approx((100 / 30) ** lam, rel=0.15)
    # Symmetric, and the variance is infinite: the sample variance keeps growing with n.
    assert abs(np.median(s)) < 0.01
    assert np.var(s[: n // 100]) < np.var(s)
    assert mantegna_sigma(1.5) == pytest.approx(0.6966, abs=1e-4)


def test_same_seed_same_trials_other_seed_other_trials():
    def trials(seed):
        opt = FpaGa(LO, HI, 10, seed=seed)
        out = []
        for _ in range(5):
            b = opt.ask()
            out.append(b.x)
            opt.tell(sphere(b.x))
        return np.vstack(out)

    np.testing.assert_array_equal(trials(1), trials(1))
    assert not np.array_equal(trials(1), trials(2))


def test_losing_trial_costs_do_not_change_any_decision():
    # What early abandon relies on: a trial that loses to its parent may report any cost
    # above the parent's (a partial ITSE) without changing the run.
    def go(inflate: bool):
        opt = FpaGa(LO, HI, 12, seed=5)
        asked = []
        for _ in range(30):
            b = opt.ask()
            asked.append(b.x)
            c = sphere(b.x)
            if inflate and b.parent_cost is not None:
                lose = c > b.parent_cost
                c = np.where(lose, b.parent_cost + 0.5 * (c - b.parent_cost), c)
            opt.tell(c)
        return np.vstack(asked), opt.best_x

    a, best_a = go(False)
    b, best_b = go(True)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(best_a, best_b)


@pytest.mark.parametrize("name", ["fpa-ga", "fpa", "ga", "random"])
def test_state_round_trip_through_json_continues_exactly(name):
    def fresh():
        return make_optimizer(name, LO, HI, population=10, seed=11)

    ref = fresh()
    run(ref, sphere, 12)

    first = fresh()
    run(first, sphere, 5)
    meta, arrays = first.get_state()
    meta = json.loads(json.dumps(meta))  # what a checkpoint stores
    second = fresh()
    second.set_state(meta, {k: np.array(v) for k, v in arrays.items()})
    run(second, sphere, 7)
    np.testing.assert_array_equal(second.best_x, ref.best_x)
    np.testing.assert_array_equal(second.population_cost(), ref.population_cost())


@pytest.mark.parametrize("name", ["cma", "de"])
def test_pickle_only_optimizers_refuse_to_save_state(name):
    opt = make_optimizer(name, LO, HI, population=10, seed=0, iterations=3)
    assert not opt.resumable
    with pytest.raises(NotResumableError):
        opt.get_state()
    close = getattr(opt, "close", None)
    if close is not None:
        close()


def test_de_budget_is_exact_and_it_can_stop_early():
    opt = make_optimizer("de", LO, HI, population=10, seed=0, iterations=4)
    sizes = []
    while (b := opt.ask()) is not None:
        sizes.append(len(b))
        opt.tell(sphere(b.x))
    assert sizes == [10] * 5  # initial population + 4 generations
    early = make_optimizer("de", LO, HI, population=10, seed=0, iterations=50)
    run(early, sphere, 2)  # closes the scipy thread mid-run
    assert early._thread is not None and not early._thread.is_alive()


def test_fpa_ga_iteration_costs_one_population():
    opt = FpaGa(LO, HI, 16, seed=0)
    for _ in range(4):
        b = opt.ask()
        assert b.x.shape == (16, 8)
        opt.tell(sphere(b.x))


def test_bad_input_gives_clear_errors():
    with pytest.raises(ValueError, match="unknown name 'nelder'"):
        make_optimizer("nelder", LO, HI)
    with pytest.raises(ValueError, match="switch_probability"):
        FpaGa(LO, HI, 10, switch_probability=1.5)
    with pytest.raises(ValueError, match="population"):
        FpaGa(LO, HI, 2)
    with pytest.raises(ValueError, match="upper bound"):
        FpaGa(HI, LO, 10)
    opt = FpaGa(LO, HI, 10)
    b = opt.ask()
    with pytest.raises(RuntimeError, match="not been told"):
        opt.ask()
    with pytest.raises(ValueError, match="expected 10 costs"):
        opt.tell(sphere(b.x)[:3])
