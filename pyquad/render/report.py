"""``report.md`` of ``quadbench reproduce``: tables, figures and the provenance of every number."""

from __future__ import annotations

import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Union

from .._core import __version__
from ..fileio import atomic_write_bytes
from ..metrics import HOVER_ROTOR_SPEED, HOVER_THRUST
from ..names import controller_label
from ..results import Budget, MonteCarloResult, ScenarioResult, TuneRecord
from .files import montecarlo_stems, result_stems
from .tables import controller_cell, montecarlo_table, scenario_table, to_markdown

PathLike = Union[str, Path]


def _files(stem: str) -> str:
    return ", ".join(f"[{ext}]({stem}.{ext})" for ext in ("md", "csv", "tex", "json"))


def _limit_words(limit: float) -> str:
    ratio = limit / HOVER_ROTOR_SPEED
    return (
        f"{limit:.0f} rad/s ({ratio:.1f}x the hover speed, a thrust-to-weight ratio of "
        f"{ratio**2:.0f})"
    )


def _scenario_section(
    res: ScenarioResult, figures: bool, level: str = "##", per_controller: bool = True
) -> list[str]:
    """``per_controller``: link the per-controller figures (written unless an actuator check)."""
    fig = "Figure 4" if res.scenario == "nominal" else "Figure 5"
    stem, fstem, rstem = result_stems(res)
    limited = res.max_rotor_speed is not None
    out = [
        f"{level} {res.table_name}: {res.scenario} scenario"
        + (f", rotors limited to {res.max_rotor_speed:.0f} rad/s" if limited else ""),
        "",
        to_markdown(scenario_table(res)),
        f"Files: {_files(stem)}.",
        "",
    ]
    unstable = [r for r in res.rows if not r.stable]
    if unstable:
        out += [
            "Unstable runs: "
            + "; ".join(f"{r.controller.upper()} {r.verdict}" for r in unstable)
            + ".",
            "",
        ]
    if figures:
        out += [f"![{fig}]({fstem}.png)", "", f"{fig}: [PNG]({fstem}.png), [PDF]({fstem}.pdf)."]
        if per_controller:
            out[-1] += (
                " Tracking errors and U1..U4 per controller: "
                + ", ".join(
                    f"[{r.controller.upper()}](runs/{rstem}_{controller_label(r.controller)}.png)"
                    for r in res.rows
                )
                + "."
            )
        out.append("")
    return out


def _comparison(
    nom: ScenarioResult, rob: ScenarioResult, shipped: tuple[ScenarioResult, ScenarioResult] | None
) -> list[str]:
    cols = ["Controller", "Table 3 ours", "Table 3 paper", "Table 4 ours", "Table 4 paper"]
    if shipped:
        cols += ["Table 3 shipped gains", "Table 4 shipped gains"]
    out = ["| " + " | ".join(cols) + " |", "|---" + "|---:" * (len(cols) - 1) + "|"]
    for r in nom.rows:
        rr = rob.row(r.controller)
        cells = [controller_cell(r.controller), r.verdict, r.paper_verdict, rr.verdict]
        cells.append(rr.paper_verdict)
        if shipped:
            cells += [shipped[0].row(r.controller).verdict, shipped[1].row(r.controller).verdict]
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return out


def _provenance(
    budget: Budget,
    nominal: ScenarioResult,
    robust: ScenarioResult,
    montecarlo: MonteCarloResult,
    command: str | None,
    wall_time: float,
    workers: int,
) -> list[str]:
    seeds = montecarlo.seeds
    # A rotor-speed limit of the whole study (tuning and every table), not the actuator check.
    limit = nominal.max_rotor_speed
    tuned_for = "" if limit is None else f", rotors limited to {limit:.0f} rad/s"
    return [
        "## Provenance",
        "",
        f"- Package: quadbench {__version__} (Python {platform.python_version()})",
        f"- Command: `{command or 'pyquad.studies.reproduce()'}`",
        f"- Tuning budget: {budget.name.split(' ')[0]}, population {budget.population} x "
        f"{budget.iterations} iterations per controller, minimising the nominal ITSE "
        f"(Eq. 68){tuned_for}; {workers} workers",
        f"- Simulation: RK4, dt = {nominal.dt:g} s, T = {nominal.duration:g} s, spiral of "
        "Eq. 67 from (5, 0, 0)",
        f"- Table 3: nominal plant (5.2 kg, no disturbance). Table 4: robust scenario "
        f"(+20 % mass, disturbance 2 sin(5t) r) with disturbance seed {robust.seed}",
        f"- Monte Carlo: robust scenario, disturbance seeds {seeds[0]}..{seeds[-1]} "
        f"({len(seeds)} runs per controller)"
        if seeds
        else "- Monte Carlo: no seeds",
        *(
            []
            if limit is None
            else [
                f"- Rotor-speed limit (not in the paper): rotor speeds limited to "
                f"{_limit_words(limit)} (torque before thrust) in tuning, Tables 3 and 4 and "
                "the Monte Carlo study; U is what those rotors produce"
            ]
        ),
        "- Every number below comes from the gains in the Tuning table; each table's JSON "
        "file repeats this provenance with the gains' own (seed, budget, optimizer, ITSE).",
        f"- Total wall time: {wall_time:.0f} s",
        "",
    ]


def _tuning(tuning: Sequence[TuneRecord]) -> list[str]:
    lines = [
        "## Tuning",
        "",
        "| Controller | Population x iterations | Seed | Optimizer | Best nominal ITSE | "
        "Wall time (s) | Gains file |",
        "|---|---:|---:|---|---:|---:|---|",
    ]
    for t in tuning:
        lines.append(
            f"| {t.controller.upper()} | {t.budget.population} x {t.budget.iterations} | "
            f"{t.seed} | {t.optimizer} | {t.best_itse:.6g} | {t.wall_time:.1f} | "
            f"[{t.gains_file}]({t.gains_file}) |"
        )
    return lines


def _summary(
    nominal: ScenarioResult,
    robust: ScenarioResult,
    shipped: tuple[ScenarioResult, ScenarioResult] | None,
) -> list[str]:
    limit = nominal.max_rotor_speed
    lines = ["", "## Summary", ""]
    lines += _comparison(nominal, robust, shipped)
    lines += [""]
    if shipped:
        lines += [
            '"shipped": the package\'s full paper-budget tuned gains '
            "(`pyquad.tuned_gains`"
            + ("" if limit is None else ", tuned without a rotor-speed limit")
            + "), same scenarios"
            + ("" if limit is None else " and the same limit")
            + ", for comparison with this run's budget.",
            "",
        ]
    lines += [
        f"Ranking, nominal (ours): {' < '.join(c.upper() for c in nominal.ranking())}. "
        f"Robust (ours): {' < '.join(c.upper() for c in robust.ranking())}.",
        "",
    ]
    if limit is None:
        lines += [
            f"The paper states no actuator limits and none are applied here; the tables give "
            f"peak thrust over the hover thrust ({HOVER_THRUST:.1f} N) and peak rotor speed "
            f"(hover: {HOVER_ROTOR_SPEED:.0f} rad/s), so a low ITSE that needs an implausible "
            "actuator is visible.",
            "",
        ]
    else:
        lines += [
            f"The paper states no actuator limits; here the rotor speeds are limited to "
            f"{_limit_words(limit)} (torque before thrust) in tuning and in every table, and "
            f"the plant receives the U those rotors produce. The tables give peak thrust "
            f"over the hover thrust ({HOVER_THRUST:.1f} N) and peak rotor speed.",
            "",
        ]
    return lines


def _montecarlo(montecarlo: MonteCarloResult, tuned_for: str, figures: bool) -> list[str]:
    mc_stem, mc_fig = montecarlo_stems(montecarlo)
    lines = [
        "## Monte Carlo robustness" + tuned_for,
        "",
        to_markdown(montecarlo_table(montecarlo)),
        f"Files: {_files(mc_stem)}.",
        "",
    ]
    if figures:
        lines += [f"![Monte Carlo box plot]({mc_fig}.png)", ""]
    return lines


def _limited(limited: Sequence[ScenarioResult], figures: bool) -> list[str]:
    if not limited:
        return []
    lim = limited[0].max_rotor_speed or float("nan")
    lines = [
        "## Beyond the paper: the same gains with a rotor-speed limit",
        "",
        f"The paper's model has no actuator limits. Here the rotor speeds are limited "
        f"to {_limit_words(lim)} (torque before thrust) and U is what those rotors "
        "produce (so no rotor gives negative thrust either); the gains are unchanged.",
        "",
    ]
    for res in limited:
        lines += _scenario_section(res, figures, level="###", per_controller=False)
    return lines


def write_report(
    out_dir: PathLike,
    *,
    budget: Budget,
    tuning: Sequence[TuneRecord],
    nominal: ScenarioResult,
    robust: ScenarioResult,
    montecarlo: MonteCarloResult,
    limited: Sequence[ScenarioResult] = (),
    shipped: tuple[ScenarioResult, ScenarioResult] | None = None,
    command: str | None = None,
    wall_time: float = float("nan"),
    workers: int = 2,
    figures: bool = True,
) -> Path:
    """Write ``out_dir/report.md`` (links are relative to it) and return its path."""
    limit = nominal.max_rotor_speed
    lines = [
        "# quadbench reproduction report",
        "",
        'Kareem, Oleiwi, Mohamed, "Optimal Trajectory Tracking: A Comparative Study of '
        'Autonomous Quadcopter Controllers", Sec. 5: Tables 3 and 4, Figures 4 and 5, and a '
        "Monte Carlo robustness study beyond the paper.",
        "",
    ]
    lines += _provenance(budget, nominal, robust, montecarlo, command, wall_time, workers)
    lines += _tuning(tuning)
    lines += _summary(nominal, robust, shipped)
    lines += _scenario_section(nominal, figures)
    lines += _scenario_section(robust, figures)
    tuned_for = "" if limit is None else f", rotors limited to {limit:.0f} rad/s"
    lines += _montecarlo(montecarlo, tuned_for, figures)
    lines += _limited(limited, figures)
    p = Path(out_dir) / "report.md"
    return atomic_write_bytes(p, ("\n".join(lines) + "\n").encode())
