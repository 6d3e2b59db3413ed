"""The paper's experiments (Sec. 5): Table 3 (nominal), Table 4 (robust), a Monte Carlo
study of the robust scenario over disturbance seeds, and ``reproduce``, which tunes all
five controllers and runs everything into one report.

Results are plain frozen dataclasses that round-trip through JSON, so committed
reference numbers (``pyquad/data/results``) can be compared with a fresh run.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np

from . import __version__
from .engine import CONTROLLERS, SCENARIOS, SimResult, evaluate, simulate
from .gains import example_gains, load_gains, parse_gains
from .metrics import HOVER_ROTOR_SPEED, TrackingCost, tracking_cost, verdict

PathLike = Union[str, Path]

#: The paper's ITSE, Table 3 (nominal) and Table 4 (robust); None where it reports "unstable".
PAPER_ITSE: dict[str, dict[str, float | None]] = {
    "nominal": {"pid": 0.1564, "bsc": 0.1253, "ibsc": 0.1355, "smc": 0.6579, "ismc": 0.2896},
    "robust": {"pid": None, "bsc": 0.5262, "ibsc": None, "smc": 6.9857, "ismc": None},
}
PAPER_TABLE: dict[str, str] = {"nominal": "Table 3", "robust": "Table 4"}

#: Disturbance seeds of the Monte Carlo study: 0..N-1.
DEFAULT_MC_SEEDS = 20
#: Rotor-speed limit of reproduce's actuator check (beyond the paper): twice the hover
#: speed, i.e. a thrust-to-weight ratio of 4, generous for a real heavy multirotor.
ROTOR_LIMIT_OVER_HOVER = 2.0


def paper_verdict(scenario: str, controller: str) -> str:
    value = PAPER_ITSE.get(scenario, {}).get(controller, math.nan)
    if value is None:
        return "unstable"
    return "-" if math.isnan(value) else f"{value:.4f}"


# --------------------------------------------------------------------------- budgets


@dataclass(frozen=True)
class Budget:
    """Tuning budget per controller: FPA-GA population and iterations."""

    name: str
    population: int
    iterations: int

    @property
    def evaluations(self) -> int:
        return self.population * (self.iterations + 1)

    def __repr__(self) -> str:
        return f"Budget({self.name!r}, {self.population} x {self.iterations})"


#: "paper" is Table 2's; "quick" has a fifth of its evaluations: ``reproduce`` took 141 s
#: with it on two cores and came within 0.5-8 % of the paper-budget ITSE (docs/results.md).
BUDGETS: dict[str, Budget] = {
    "quick": Budget("quick", population=40, iterations=400),
    "paper": Budget("paper", population=80, iterations=1000),
}


def get_budget(
    budget: str | Budget, population: int | None = None, iterations: int | None = None
) -> Budget:
    """A named budget, optionally with its population or iterations overridden."""
    if isinstance(budget, str):
        if budget not in BUDGETS:
            raise ValueError(f"budget: unknown name {budget!r}; allowed: {', '.join(BUDGETS)}")
        budget = BUDGETS[budget]
    if population is None and iterations is None:
        return budget
    pop = budget.population if population is None else int(population)
    its = budget.iterations if iterations is None else int(iterations)
    if pop < 2 or its < 0:
        raise ValueError(f"budget: population must be >= 2 and iterations >= 0, got {pop} x {its}")
    return Budget(f"{budget.name} ({pop} x {its})", pop, its)


# --------------------------------------------------------------------------- gains sets


class GainsError(ValueError):
    """A gains directory or file that cannot be used; the message names the file."""


@dataclass(frozen=True, repr=False)
class GainsEntry:
    """One controller's gains and where they came from."""

    controller: str
    gains: np.ndarray
    source: str  # file (as given, or package-relative for shipped files) or "example gains"
    provenance: dict = field(default_factory=dict)  # the gains file's extra keys

    def __repr__(self) -> str:
        return f"GainsEntry({self.controller}, {len(self.gains)} gains from {self.source})"


GainsSet = Mapping[str, GainsEntry]

_PROVENANCE_SKIP = ("controller", "gains")


def _check_controllers(controllers: Iterable[str]) -> tuple[str, ...]:
    out = tuple(controllers)
    bad = [c for c in out if c not in CONTROLLERS]
    if bad:
        raise ValueError(
            f"controller: unknown name(s) {', '.join(map(repr, bad))}; "
            f"allowed: {', '.join(CONTROLLERS)}"
        )
    if not out:
        raise ValueError("controller: at least one is needed")
    return out


def _entry_from_file(path: Path, controller: str, source: str) -> GainsEntry:
    try:
        file_ctrl, gains = load_gains(path)
    except ValueError as exc:
        raise GainsError(str(exc)) from exc
    if file_ctrl != controller:
        raise GainsError(f"{source}: holds gains for {file_ctrl!r}, expected {controller!r}")
    doc = json.loads(path.read_text())
    prov = {k: v for k, v in doc.items() if k not in _PROVENANCE_SKIP}
    return GainsEntry(controller, gains, source, prov)


def shipped_gains_available(controller: str) -> bool:
    ref = resources.files("pyquad") / "data" / "tuned_gains" / f"{controller}.json"
    return ref.is_file()


def _shipped_entry(controller: str) -> GainsEntry:
    rel = f"pyquad/data/tuned_gains/{controller}.json"
    ref = resources.files("pyquad") / "data" / "tuned_gains" / f"{controller}.json"
    if not ref.is_file():
        raise GainsError(
            f"{rel}: the shipped tuned gains for {controller} are not in this package; "
            "pass --gains-dir DIR (the --out of `quadbench tune`) or use the example gains"
        )
    try:
        data = json.loads(ref.read_text())
        file_ctrl, gains = parse_gains(data, rel)
    except (ValueError, json.JSONDecodeError) as exc:
        raise GainsError(f"{rel}: {exc}") from exc
    if file_ctrl != controller:
        raise GainsError(f"{rel}: holds gains for {file_ctrl!r}, expected {controller!r}")
    prov = {k: v for k, v in data.items() if k not in _PROVENANCE_SKIP}
    return GainsEntry(controller, gains, f"shipped tuned gains ({rel})", prov)


def gains_file_in(gains_dir: PathLike, controller: str) -> Path:
    """The gains file of ``controller`` in a directory: ``DIR/<ctrl>/gains.json`` (the layout
    ``quadbench tune --out DIR`` writes) or ``DIR/<ctrl>.json`` (the shipped layout)."""
    d = Path(gains_dir)
    if not d.exists():
        raise GainsError(f"{d}: gains directory does not exist")
    if not d.is_dir():
        raise GainsError(f"{d}: is not a directory (expected the --out of quadbench tune)")
    candidates = (d / controller / "gains.json", d / f"{controller}.json")
    for p in candidates:
        if p.is_file():
            return p
    raise GainsError(
        f"{d}: no gains for {controller} (looked for {candidates[0]} and {candidates[1]})"
    )


def load_gains_set(
    gains_dir: PathLike | None = None,
    controllers: Iterable[str] = CONTROLLERS,
    *,
    example: bool = False,
) -> dict[str, GainsEntry]:
    """Gains of several controllers: the shipped tuned gains by default, those of a tuning
    directory (``gains_dir``), or the hand-chosen example gains (``example=True``).

    Raises GainsError naming the file for a missing directory or file, a malformed file
    or one that holds another controller's gains.
    """
    ctrls = _check_controllers(controllers)
    if example and gains_dir is not None:
        raise ValueError("gains: give either a gains directory or example=True, not both")
    out: dict[str, GainsEntry] = {}
    for c in ctrls:
        if example:
            out[c] = GainsEntry(
                c,
                example_gains(c),
                "example gains (pyquad/data/example_gains)",
                {"note": "hand-chosen, not tuned"},
            )
        elif gains_dir is not None:
            p = gains_file_in(gains_dir, c)
            out[c] = _entry_from_file(p, c, str(p))
        else:
            out[c] = _shipped_entry(c)
    return out


# --------------------------------------------------------------------------- provenance


def gains_provenance(gains_set: GainsSet) -> dict[str, dict]:
    """Per controller: the gains' source and the provenance keys their file carries
    (seed, budget, optimizer, wall time, ITSE reached, command; a history is left out)."""
    return {
        c: {"source": e.source, **{k: v for k, v in e.provenance.items() if k != "history"}}
        for c, e in gains_set.items()
    }


def provenance(gains_set: GainsSet, command: str | None = None, **extra: Any) -> dict:
    d: dict[str, Any] = {"package": "quadbench", "version": __version__}
    if command:
        d["command"] = command
    d.update(extra)
    d["gains"] = gains_provenance(gains_set)
    return d


# --------------------------------------------------------------------------- scenario tables


@dataclass(frozen=True, repr=False)
class RunRow:
    """One controller's run in one scenario: ITSE, how it ended, what it cost."""

    controller: str
    scenario: str
    seed: int
    itse: float
    status: str
    reason: str
    t_end: float
    cost: TrackingCost
    source: str = ""

    @property
    def stable(self) -> bool:
        return self.status == "ok"

    @property
    def verdict(self) -> str:
        return verdict(self.status, self.itse, self.t_end, self.reason)

    @property
    def paper_itse(self) -> float | None:
        return PAPER_ITSE.get(self.scenario, {}).get(self.controller, math.nan)

    @property
    def paper_verdict(self) -> str:
        return paper_verdict(self.scenario, self.controller)

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "scenario": self.scenario,
            "seed": self.seed,
            "itse": self.itse,
            "status": self.status,
            "reason": self.reason,
            "t_end": self.t_end,
            "verdict": self.verdict,
            "paper": self.paper_verdict,
            "cost": self.cost.as_dict(),
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, d: dict) -> RunRow:
        return cls(
            controller=d["controller"],
            scenario=d["scenario"],
            seed=int(d["seed"]),
            itse=float(d["itse"]),
            status=d["status"],
            reason=d["reason"],
            t_end=float(d["t_end"]),
            cost=TrackingCost.from_dict(d["cost"]),
            source=d.get("source", ""),
        )

    def __repr__(self) -> str:
        return f"RunRow({self.controller}, {self.scenario}, seed {self.seed}: {self.verdict})"


@dataclass(frozen=True, repr=False)
class ScenarioResult:
    """A table of the paper (3: nominal, 4: robust): one row per controller."""

    scenario: str
    seed: int
    duration: float
    dt: float
    rows: tuple[RunRow, ...]
    provenance: dict = field(default_factory=dict)
    runs: dict = field(default_factory=dict, compare=False)  # controller -> SimResult
    max_rotor_speed: float | None = None  # rad/s; None: no actuator limit (the paper's)

    @property
    def table_name(self) -> str:
        return PAPER_TABLE.get(self.scenario, self.scenario)

    def row(self, controller: str) -> RunRow:
        for r in self.rows:
            if r.controller == controller:
                return r
        raise KeyError(controller)

    def ranking(self) -> list[str]:
        """Controllers from best to worst: stable runs by ITSE, then unstable ones by survival."""
        stable = sorted((r for r in self.rows if r.stable), key=lambda r: r.itse)
        rest = sorted((r for r in self.rows if not r.stable), key=lambda r: -r.t_end)
        return [r.controller for r in stable + rest]

    def as_dict(self) -> dict:
        return {
            "kind": "scenario",
            "table": self.table_name,
            "scenario": self.scenario,
            "seed": self.seed,
            "duration": self.duration,
            "dt": self.dt,
            "max_rotor_speed": self.max_rotor_speed,
            "ranking": self.ranking(),
            "rows": [r.as_dict() for r in self.rows],
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ScenarioResult:
        return cls(
            scenario=d["scenario"],
            seed=int(d["seed"]),
            duration=float(d["duration"]),
            dt=float(d["dt"]),
            rows=tuple(RunRow.from_dict(r) for r in d["rows"]),
            provenance=d.get("provenance", {}),
            max_rotor_speed=d.get("max_rotor_speed"),
        )

    def __repr__(self) -> str:
        body = "; ".join(f"{r.controller} {r.verdict}" for r in self.rows)
        return f"ScenarioResult({self.table_name}, {self.scenario}, seed {self.seed}: {body})"


def run_scenario(
    gains_set: GainsSet,
    scenario: str = "nominal",
    *,
    seed: int = 0,
    duration: float = 20.0,
    dt: float = 0.001,
    max_rotor_speed: float | None = None,
    command: str | None = None,
) -> ScenarioResult:
    """Every controller of ``gains_set`` once in ``scenario``: the rows of Table 3 or 4.

    ``max_rotor_speed`` (rad/s) limits the rotors - an actuator limit the paper does not
    have, for checking what its gains do on a real vehicle. The recorded runs are kept in
    ``.runs`` for the figures.
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario: unknown name {scenario!r}; allowed: {', '.join(SCENARIOS)}")
    rows, runs = [], {}
    for c, entry in gains_set.items():
        res = simulate(
            c, entry.gains, scenario, duration, dt, seed, max_rotor_speed=max_rotor_speed
        )
        runs[c] = res
        rows.append(_row(res, seed, entry.source))
    limit = None if max_rotor_speed is None else float(max_rotor_speed)
    prov = provenance(
        gains_set,
        command,
        scenario=scenario,
        seed=seed,
        duration=duration,
        dt=dt,
        max_rotor_speed=limit,
    )
    return ScenarioResult(
        scenario, int(seed), float(duration), float(dt), tuple(rows), prov, runs, limit
    )


def _row(res: SimResult, seed: int, source: str) -> RunRow:
    return RunRow(
        controller=res.controller,
        scenario=res.scenario,
        seed=int(seed),
        itse=float(res.itse),
        status=res.status,
        reason=res.reason,
        t_end=float(res.t_end),
        cost=tracking_cost(res),
        source=source,
    )


def nominal_table(gains_set: GainsSet, **kw: Any) -> ScenarioResult:
    """Table 3: the nominal scenario."""
    return run_scenario(gains_set, "nominal", **kw)


def robustness_table(gains_set: GainsSet, **kw: Any) -> ScenarioResult:
    """Table 4: +20 % mass and the seeded random disturbance (seed 0 by default)."""
    return run_scenario(gains_set, "robust", **kw)


# --------------------------------------------------------------------------- Monte Carlo


@dataclass(frozen=True, repr=False)
class MonteCarloRow:
    """One controller over many disturbance seeds. Statistics are over the stable runs."""

    controller: str
    seeds: tuple[int, ...]
    itse: tuple[float, ...]
    status: tuple[str, ...]
    t_end: tuple[float, ...]

    @property
    def stable_itse(self) -> np.ndarray:
        return np.array([v for v, s in zip(self.itse, self.status) if s == "ok"], dtype=float)

    @property
    def n_unstable(self) -> int:
        return sum(s != "ok" for s in self.status)

    @property
    def unstable_share(self) -> float:
        return self.n_unstable / len(self.status) if self.status else math.nan

    @property
    def mean(self) -> float:
        v = self.stable_itse
        return float(np.mean(v)) if v.size else math.nan

    @property
    def std(self) -> float:
        """Sample standard deviation (ddof = 1); NaN with fewer than two stable runs."""
        v = self.stable_itse
        return float(np.std(v, ddof=1)) if v.size > 1 else math.nan

    @property
    def worst(self) -> float:
        v = self.stable_itse
        return float(np.max(v)) if v.size else math.nan

    @property
    def worst_seed(self) -> int | None:
        ok = [(v, s) for v, s, st in zip(self.itse, self.seeds, self.status) if st == "ok"]
        return max(ok)[1] if ok else None

    @property
    def unstable_seeds(self) -> list[int]:
        return [s for s, st in zip(self.seeds, self.status) if st != "ok"]

    def summary(self) -> dict:
        return {
            "mean": self.mean,
            "std": self.std,
            "worst": self.worst,
            "worst_seed": self.worst_seed,
            "unstable_share": self.unstable_share,
            "n_runs": len(self.seeds),
            "n_unstable": self.n_unstable,
            "unstable_seeds": self.unstable_seeds,
        }

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "seeds": list(self.seeds),
            "itse": list(self.itse),
            "status": list(self.status),
            "t_end": list(self.t_end),
            "summary": self.summary(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> MonteCarloRow:
        return cls(
            d["controller"],
            tuple(int(s) for s in d["seeds"]),
            tuple(float(v) for v in d["itse"]),
            tuple(d["status"]),
            tuple(float(v) for v in d["t_end"]),
        )

    def __repr__(self) -> str:
        return (
            f"MonteCarloRow({self.controller}, {len(self.seeds)} seeds: mean {self.mean:.4g}, "
            f"worst {self.worst:.4g}, unstable {self.n_unstable})"
        )


@dataclass(frozen=True, repr=False)
class MonteCarloResult:
    scenario: str
    duration: float
    dt: float
    rows: tuple[MonteCarloRow, ...]
    provenance: dict = field(default_factory=dict)
    max_rotor_speed: float | None = None  # rad/s; None: no actuator limit (the paper's)

    @property
    def seeds(self) -> tuple[int, ...]:
        return self.rows[0].seeds if self.rows else ()

    def row(self, controller: str) -> MonteCarloRow:
        for r in self.rows:
            if r.controller == controller:
                return r
        raise KeyError(controller)

    def as_dict(self) -> dict:
        d: dict[str, Any] = {
            "kind": "montecarlo",
            "scenario": self.scenario,
            "duration": self.duration,
            "dt": self.dt,
        }
        if self.max_rotor_speed is not None:
            # Only when set, so an unlimited study's file is the one it always was.
            d["max_rotor_speed"] = self.max_rotor_speed
        d.update(
            seeds=list(self.seeds),
            rows=[r.as_dict() for r in self.rows],
            provenance=self.provenance,
        )
        return d

    @classmethod
    def from_dict(cls, d: dict) -> MonteCarloResult:
        return cls(
            d["scenario"],
            float(d["duration"]),
            float(d["dt"]),
            tuple(MonteCarloRow.from_dict(r) for r in d["rows"]),
            d.get("provenance", {}),
            d.get("max_rotor_speed"),
        )

    def __repr__(self) -> str:
        return (
            f"MonteCarloResult({self.scenario}, {len(self.seeds)} seeds, "
            f"{len(self.rows)} controllers)"
        )


def _seed_list(seeds: int | Sequence[int]) -> tuple[int, ...]:
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds: {seeds} is not allowed; allowed: an integer >= 1")
        return tuple(range(int(seeds)))
    out = tuple(int(s) for s in seeds)
    if not out or min(out) < 0:
        raise ValueError("seeds: need at least one seed, all >= 0")
    return out


def monte_carlo(
    gains_set: GainsSet,
    seeds: int | Sequence[int] = DEFAULT_MC_SEEDS,
    *,
    scenario: str = "robust",
    duration: float = 20.0,
    dt: float = 0.001,
    max_rotor_speed: float | None = None,
    command: str | None = None,
) -> MonteCarloResult:
    """The robust scenario over many disturbance seeds (``seeds``: N for 0..N-1, or a list).

    ``max_rotor_speed`` (rad/s) limits the rotors of every run, as in ``run_scenario``.
    """
    seed_list = _seed_list(seeds)
    limit = None if max_rotor_speed is None else float(max_rotor_speed)
    rows = []
    for c, entry in gains_set.items():
        batch = entry.gains[None, :]
        itse, status, t_end = [], [], []
        for s in seed_list:
            r = evaluate(c, batch, scenario, duration, dt, s, max_rotor_speed=limit)
            itse.append(float(r.itse[0]))
            status.append(str(r.status[0]))
            t_end.append(float(r.t_end[0]))
        rows.append(MonteCarloRow(c, seed_list, tuple(itse), tuple(status), tuple(t_end)))
    extra: dict[str, Any] = {} if limit is None else {"max_rotor_speed": limit}
    prov = provenance(
        gains_set,
        command,
        scenario=scenario,
        seeds=list(seed_list),
        duration=duration,
        dt=dt,
        **extra,
    )
    return MonteCarloResult(scenario, float(duration), float(dt), tuple(rows), prov, limit)


# --------------------------------------------------------------------------- saving


def save_json(result: ScenarioResult | MonteCarloResult, path: PathLike) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(result.as_dict(), indent=2, allow_nan=True) + "\n")
    return p


def load_result(path: PathLike) -> ScenarioResult | MonteCarloResult:
    d = json.loads(Path(path).read_text())
    if d.get("kind") == "montecarlo":
        return MonteCarloResult.from_dict(d)
    return ScenarioResult.from_dict(d)


def committed_result(name: str) -> ScenarioResult | MonteCarloResult:
    """A reference result committed in the package (``pyquad/data/results``), made by
    ``quadbench nominal``, ``robustness`` or ``montecarlo`` on the shipped tuned gains:
    ``name`` is "nominal", "robust" or "montecarlo"."""
    if name not in STEMS:
        raise ValueError(f"name: unknown result {name!r}; allowed: {', '.join(STEMS)}")
    ref = resources.files("pyquad") / "data" / "results" / f"{STEMS[name]}.json"
    if not ref.is_file():
        raise ValueError(f"no committed result {name!r} (pyquad/data/results/{STEMS[name]}.json)")
    d = json.loads(ref.read_text())
    if d.get("kind") == "montecarlo":
        return MonteCarloResult.from_dict(d)
    return ScenarioResult.from_dict(d)


#: Output file stems under --out, per experiment.
STEMS = {"nominal": "table3_nominal", "robust": "table4_robust", "montecarlo": "montecarlo"}
FIGURE_STEMS = {
    "nominal": "figure4_nominal",
    "robust": "figure5_robust",
    "montecarlo": "montecarlo_boxplot",
}


def write_scenario(
    result: ScenarioResult, out_dir: PathLike, *, figures: bool = True, per_controller: bool = True
) -> list[Path]:
    """Table (md, csv, tex, json) and, with ``figures``, the overlay and per-controller
    figures (png, pdf) of a scenario result into ``out_dir``."""
    from . import tables

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem, fstem, rstem = result_stems(result)
    paths = tables.write_table(tables.scenario_table(result), out / stem)
    paths.append(save_json(result, out / f"{stem}.json"))
    if figures and result.runs:
        from . import figures as figs

        paths += figs.overlay_figure(result.runs, out / fstem, title=_figure_title(result))
        for c, res in result.runs.items() if per_controller else ():
            paths += figs.controller_figure(res, out / "runs" / f"{rstem}_{c}")
    return paths


def _limit_suffix(max_rotor_speed: float | None) -> str:
    return "" if max_rotor_speed is None else "_limited"


def result_stems(result: ScenarioResult) -> tuple[str, str, str]:
    """File stems of a scenario result: table, overlay figure, per-controller figures."""
    suffix = _limit_suffix(result.max_rotor_speed)
    return (
        STEMS[result.scenario] + suffix,
        FIGURE_STEMS[result.scenario] + suffix,
        result.scenario + suffix,
    )


def _figure_title(result: ScenarioResult) -> str:
    what = (
        "nominal plant"
        if result.scenario == "nominal"
        else f"+20 % mass and random disturbance (seed {result.seed})"
    )
    fig = "Figure 4" if result.scenario == "nominal" else "Figure 5"
    if result.max_rotor_speed is not None:
        what += f", rotors limited to {result.max_rotor_speed:.0f} rad/s"
    return f"{fig} - responses with {what}"


def montecarlo_stems(result: MonteCarloResult) -> tuple[str, str]:
    """File stems of a Monte Carlo result: table, box plot."""
    suffix = _limit_suffix(result.max_rotor_speed)
    return STEMS["montecarlo"] + suffix, FIGURE_STEMS["montecarlo"] + suffix


def write_montecarlo(
    result: MonteCarloResult, out_dir: PathLike, *, figures: bool = True
) -> list[Path]:
    from . import tables

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem, fstem = montecarlo_stems(result)
    paths = tables.write_table(tables.montecarlo_table(result), out / stem)
    paths.append(save_json(result, out / f"{stem}.json"))
    if figures:
        from . import figures as figs

        paths += figs.boxplot_figure(result, out / fstem)
    return paths


# --------------------------------------------------------------------------- reproduce


@dataclass(frozen=True, repr=False)
class TuneRecord:
    """What reproduce's tuning of one controller produced."""

    controller: str
    budget: Budget
    seed: int
    optimizer: str
    best_itse: float
    wall_time: float
    gains_file: str

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "budget": self.budget.name,
            "population": self.budget.population,
            "iterations": self.budget.iterations,
            "seed": self.seed,
            "optimizer": self.optimizer,
            "best_itse": self.best_itse,
            "wall_time": self.wall_time,
            "gains_file": self.gains_file,
        }

    def __repr__(self) -> str:
        return (
            f"TuneRecord({self.controller}, {self.budget!r}, ITSE {self.best_itse:.4g}, "
            f"{self.wall_time:.1f} s)"
        )


@dataclass(frozen=True, repr=False)
class ReproduceResult:
    out_dir: Path
    budget: Budget
    tuning: tuple[TuneRecord, ...]
    nominal: ScenarioResult
    robust: ScenarioResult
    montecarlo: MonteCarloResult
    limited: tuple[ScenarioResult, ...]  # the actuator check; empty if tuned with a limit
    shipped: tuple[ScenarioResult, ScenarioResult] | None
    report: Path
    wall_time: float
    max_rotor_speed: float | None = None  # rad/s of tuning and every table; None: no limit

    def __repr__(self) -> str:
        return (
            f"ReproduceResult({self.budget!r}, {len(self.tuning)} controllers, "
            f"{self.wall_time:.0f} s, report {self.report})"
        )


def reproduce(
    budget: str | Budget = "quick",
    out_dir: PathLike = "reproduce",
    *,
    controllers: Iterable[str] = CONTROLLERS,
    seed: int = 0,
    workers: int = 2,
    seeds: int | Sequence[int] = DEFAULT_MC_SEEDS,
    duration: float = 20.0,
    dt: float = 0.001,
    optimizer: str = "fpa-ga",
    max_rotor_speed: float | None = None,
    resume: bool = False,
    figures: bool = True,
    progress: bool = True,
    command: str | None = None,
    log: Callable[[str], None] = print,
) -> ReproduceResult:
    """Tune every controller (nominal ITSE, Sec. 4), run Table 3, Table 4 and the Monte Carlo
    study with the tuned gains, and write ``out_dir/report.md`` with tables, figures and
    the provenance of every number.

    Tuning output goes to ``out_dir/tuning/<ctrl>/``; ``resume`` continues an interrupted
    tuning there. With the shipped tuned gains present, the report also gives their
    Table 3/4 numbers for comparison.

    Without ``max_rotor_speed`` the model is the paper's, and the report adds an actuator
    check: the tuned gains rerun with the rotors limited to twice the hover speed. With
    ``max_rotor_speed`` (rad/s) the rotors are limited to it everywhere - in tuning, in
    Tables 3 and 4 and in the Monte Carlo study, and for the shipped gains compared with -
    so the whole study is of one vehicle with bounded actuators.
    """
    from . import tuning  # the tuner lives in its own module; imported only when needed

    ctrls = _check_controllers(controllers)
    b = get_budget(budget)
    # Checked before any tuning starts; the tuner's own check gives the same message.
    limit = tuning.check_max_rotor_speed(max_rotor_speed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = []
    for c in ctrls:
        log(
            f"tuning {c}: {b.population} x {b.iterations}, seed {seed}, {workers} workers"
            + ("" if limit is None else f", rotors <= {limit:g} rad/s")
        )
        tr = tuning.tune(
            c,
            scenario="nominal",
            population=b.population,
            iterations=b.iterations,
            seed=seed,
            workers=workers,
            optimizer=optimizer,
            out_dir=str(out / "tuning"),
            resume=resume,
            duration=duration,
            dt=dt,
            max_rotor_speed=limit,
            progress=progress,
        )
        gfile = gains_file_in(out / "tuning", c)
        records.append(
            TuneRecord(
                c,
                b,
                seed,
                optimizer,
                float(tr.best_itse),
                float(tr.wall_time),
                gfile.relative_to(out).as_posix(),
            )
        )
        log(f"tuned {c}: ITSE {tr.best_itse:.6g} in {tr.wall_time:.1f} s")
    tuned = load_gains_set(out / "tuning", ctrls)
    # Sources relative to the report, so the report does not depend on where it was run.
    tuned = {
        c: GainsEntry(
            c,
            e.gains,
            Path(e.source).relative_to(out).as_posix()
            if Path(e.source).is_relative_to(out)
            else e.source,
            e.provenance,
        )
        for c, e in tuned.items()
    }
    log("running Table 3 (nominal), Table 4 (robust) and the Monte Carlo study")
    sim = {"duration": duration, "dt": dt, "max_rotor_speed": limit}
    nom = nominal_table(tuned, **sim, command=command)
    rob = robustness_table(tuned, **sim, command=command)
    mc = monte_carlo(tuned, seeds, **sim, command=command)
    limited: tuple[ScenarioResult, ...] = ()
    if limit is None:
        check = dict(sim, max_rotor_speed=ROTOR_LIMIT_OVER_HOVER * HOVER_ROTOR_SPEED)
        limited = (
            nominal_table(tuned, **check, command=command),
            robustness_table(tuned, **check, command=command),
        )
    write_scenario(nom, out, figures=figures)
    write_scenario(rob, out, figures=figures)
    write_montecarlo(mc, out, figures=figures)
    for lim in limited:
        write_scenario(lim, out, figures=figures, per_controller=False)
    shipped = None
    if all(shipped_gains_available(c) for c in ctrls):
        ship = load_gains_set(None, ctrls)
        shipped = (nominal_table(ship, **sim), robustness_table(ship, **sim))
    wall = time.perf_counter() - t0
    from .report import write_report

    report = write_report(
        out,
        budget=b,
        tuning=records,
        nominal=nom,
        robust=rob,
        montecarlo=mc,
        limited=limited,
        shipped=shipped,
        command=command,
        wall_time=wall,
        workers=workers,
        figures=figures,
    )
    log(f"report: {report} ({wall:.0f} s)")
    return ReproduceResult(
        out, b, tuple(records), nom, rob, mc, limited, shipped, report, wall, limit
    )
