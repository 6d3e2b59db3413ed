"""Tables of experiment results, rendered as Markdown, CSV and LaTeX.

A ``Table`` holds formatted cells for Markdown and LaTeX and, separately, raw values
for CSV, so that a spreadsheet gets full precision and a reader gets four digits.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from ..engine import PAPER_CONTROLLERS
from ..metrics import HOVER_ROTOR_SPEED, HOVER_THRUST
from ..results import PAPER_ITSE, MonteCarloResult, RunRow, ScenarioResult, paper_verdict

PathLike = Union[str, Path]


@dataclass(frozen=True)
class Table:
    caption: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    csv_columns: tuple[str, ...]
    csv_rows: tuple[tuple[Any, ...], ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    label: str = ""


def _num(v: float, digits: int = 4) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def _eff(v: float) -> str:
    # Three significant digits, but no exponent for the large thrusts a table may hold.
    if isinstance(v, float) and math.isfinite(v) and abs(v) >= 1000:
        return f"{v:.0f}"
    return _num(v, 3)


def _pair(peak: float, rms: float) -> str:
    return f"{_eff(peak)} / {_eff(rms)}"


def _limit_text(max_rotor_speed: float | None) -> str:
    """Caption words for an optional rotor-speed limit (empty without one)."""
    if max_rotor_speed is None:
        return ""
    return (
        f", rotor speeds limited to {max_rotor_speed:.0f} rad/s "
        f"({max_rotor_speed / HOVER_ROTOR_SPEED:.2f}x hover; not in the paper)"
    )


SCENARIO_COLUMNS = (
    "Controller",
    "ITSE (ours)",
    "ITSE (paper)",
    "U1 peak / RMS (N)",
    "U2 peak / RMS (N m)",
    "U3 peak / RMS (N m)",
    "U4 peak / RMS (N m)",
    "Peak rotor speed (rad/s)",
    "Peak T/W",
    "Peak tilt (deg)",
    "Negative rotor thrust (s)",
)
SCENARIO_CSV_COLUMNS = (
    "controller",
    "scenario",
    "seed",
    "itse",
    "status",
    "t_end",
    "reason",
    "paper_itse",
    "U1_peak",
    "U2_peak",
    "U3_peak",
    "U4_peak",
    "U1_rms",
    "U2_rms",
    "U3_rms",
    "U4_rms",
    "rotor_speed_peak",
    "rotor_speed_over_hover",
    "thrust_to_weight",
    "tilt_peak_deg",
    "negative_thrust_s",
    "gains_source",
)


BEYOND_MARK = " \u2020"  # a dagger: a law beyond the paper's five


def controller_cell(controller: str) -> str:
    """The controller's name as a table shows it, daggered when the paper has no such law."""
    return controller.upper() + ("" if controller in PAPER_CONTROLLERS else BEYOND_MARK)


def _controllers_words(controllers: tuple[str, ...]) -> str:
    beyond = [c.upper() for c in controllers if c not in PAPER_CONTROLLERS]
    paper = [c for c in controllers if c in PAPER_CONTROLLERS]
    words = "the five controllers" if len(paper) == 5 else ", ".join(c.upper() for c in paper)
    if beyond:
        words = (words + " and " if paper else "") + ", ".join(beyond) + " (beyond the paper)"
    return words


def _law_description(controller: str) -> str:
    """The registry's one line for a built-in law (geo: "geometric tracking on SE(3) (Lee,
    Leok, McClamroch 2010)"), else what the law is."""
    from pyquad import _core

    for info in _core.controller_info():
        if info["name"] == controller:
            return str(info["description"])
    return "a law written in Python or C++ outside quadbench"


def _beyond_note(controllers: tuple[str, ...]) -> tuple[str, ...]:
    beyond = [c for c in controllers if c not in PAPER_CONTROLLERS]
    if not beyond:
        return ()
    names = ", ".join(f"{c.upper()}: {_law_description(c)}" for c in beyond)
    return (f"\u2020 Beyond the paper, which has no such law ({names}).",)


def _scenario_cells(r: RunRow) -> tuple[str, ...]:
    c = r.cost
    return (
        controller_cell(r.controller),
        r.verdict,
        r.paper_verdict,
        *(_pair(p, q) for p, q in zip(c.U_peak, c.U_rms)),
        f"{_eff(c.rotor_speed_peak)} ({c.rotor_speed_ratio:.2f}x hover)",
        f"{c.thrust_to_weight:.2f}",
        f"{c.tilt_peak_deg:.1f}",
        f"{c.negative_thrust_time:.3g}",
    )


def _scenario_raw(r: RunRow) -> tuple[Any, ...]:
    c = r.cost
    return (
        r.controller,
        r.scenario,
        r.seed,
        r.itse,
        r.status,
        r.t_end,
        r.reason,
        r.paper_verdict,
        *c.U_peak,
        *c.U_rms,
        c.rotor_speed_peak,
        c.rotor_speed_ratio,
        c.thrust_to_weight,
        c.tilt_peak_deg,
        c.negative_thrust_time,
        r.source,
    )


def _scenario_caption(result: ScenarioResult) -> str:
    what = (
        "nominal plant"
        if result.scenario == "nominal"
        else f"+20 % mass and random disturbance, seed {result.seed}"
    )
    what += _limit_text(result.max_rotor_speed)
    controllers = tuple(r.controller for r in result.rows)
    return (
        f"{result.table_name}: ITSE of {_controllers_words(controllers)}, {what} "
        f"(T = {result.duration:g} s, dt = {result.dt:g} s)"
    )


def _scenario_notes(result: ScenarioResult) -> tuple[str, ...]:
    ranking = " < ".join(c.upper() for c in result.ranking())
    return (
        f"Ranking (ours, best first): {ranking}. Paper: {_paper_ranking(result.scenario)}.",
        f"Peak/RMS over the run (to divergence for an unstable run). T/W: peak U1 over the "
        f"hover thrust m g = {HOVER_THRUST:.1f} N; hover rotor speed "
        f"{HOVER_ROTOR_SPEED:.0f} rad/s. "
        + (
            "The paper states no actuator limits, so none are applied; "
            if result.max_rotor_speed is None
            else "The rotor-speed limit is ours; the paper's model has none; "
        )
        + "a real multirotor of this size has a thrust-to-weight ratio of about 2 to 3. "
        "Negative rotor thrust: time during which U1..U4 need some rotor's w^2 < 0, which "
        "a fixed-pitch rotor cannot give; the paper's plant applies U regardless.",
    ) + _beyond_note(tuple(r.controller for r in result.rows))


def scenario_table(result: ScenarioResult) -> Table:
    """Table 3 or 4: our ITSE beside the paper's, and what the tracking cost."""
    return Table(
        _scenario_caption(result),
        SCENARIO_COLUMNS,
        tuple(_scenario_cells(r) for r in result.rows),
        SCENARIO_CSV_COLUMNS,
        tuple(_scenario_raw(r) for r in result.rows),
        _scenario_notes(result),
        label=f"tab:{result.scenario}" + ("" if result.max_rotor_speed is None else "-limited"),
    )


def _paper_ranking(scenario: str) -> str:
    vals = PAPER_ITSE.get(scenario, {})
    stable = sorted((v, c) for c, v in vals.items() if v is not None)
    out = " < ".join(c.upper() for _, c in stable)
    unstable = [c.upper() for c, v in vals.items() if v is None]
    if unstable:
        out += "; unstable: " + ", ".join(unstable)
    return out


def montecarlo_table(result: MonteCarloResult) -> Table:
    """Per controller: mean, standard deviation and worst ITSE over stable runs, unstable share."""
    n = len(result.seeds)
    columns = (
        "Controller",
        "Runs",
        "Mean ITSE",
        "Std ITSE",
        "Worst ITSE (seed)",
        "Unstable",
        "Paper, Table 4",
    )
    rows, raw = [], []
    for r in result.rows:
        s = r.summary()
        worst = "-" if s["worst_seed"] is None else f"{_num(s['worst'])} ({s['worst_seed']})"
        rows.append(
            (
                controller_cell(r.controller),
                str(s["n_runs"]),
                _num(s["mean"]),
                _num(s["std"]),
                worst,
                f"{s['n_unstable']}/{s['n_runs']} ({100 * s['unstable_share']:.0f} %)",
                paper_verdict(result.scenario, r.controller),
            )
        )
        raw.append(
            (
                r.controller,
                s["n_runs"],
                s["mean"],
                s["std"],
                s["worst"],
                s["worst_seed"],
                s["n_unstable"],
                s["unstable_share"],
                paper_verdict(result.scenario, r.controller),
            )
        )
    seeds = result.seeds
    seed_text = (
        f"seeds {seeds[0]}..{seeds[-1]}"
        if seeds == tuple(range(seeds[0], seeds[-1] + 1))
        else "seeds " + ", ".join(map(str, seeds))
    )
    caption = (
        f"Monte Carlo robustness: the {result.scenario} scenario over {n} disturbance "
        f"{seed_text}{_limit_text(result.max_rotor_speed)} (T = {result.duration:g} s)"
    )
    notes = (
        "Mean, sample standard deviation and worst ITSE are over the stable runs.",
    ) + _beyond_note(tuple(r.controller for r in result.rows))
    csv_columns = (
        "controller",
        "runs",
        "mean_itse",
        "std_itse",
        "worst_itse",
        "worst_seed",
        "n_unstable",
        "unstable_share",
        "paper_table4",
    )
    return Table(
        caption, columns, tuple(rows), csv_columns, tuple(raw), notes, label="tab:montecarlo"
    )


# --------------------------------------------------------------------------- renderers


def to_markdown(table: Table, *, caption: bool = True) -> str:
    def line(cells: tuple[str, ...]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    out = []
    if caption:
        out += [f"**{table.caption}**", ""]
    out.append(line(table.columns))
    out.append("|" + "|".join("---" if i == 0 else "---:" for i in range(len(table.columns))) + "|")
    out += [line(r) for r in table.rows]
    for n in table.notes:
        out += ["", n]
    return "\n".join(out) + "\n"


def to_csv(table: Table) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(table.csv_columns)
    for r in table.csv_rows:
        w.writerow([repr(v) if isinstance(v, float) else ("" if v is None else v) for v in r])
    return buf.getvalue()


_LATEX_ESCAPES = {
    "\u2020": r"\dag{}",
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "|": r"\textbar{}",
    "<": r"\textless{}",
    ">": r"\textgreater{}",
}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_ESCAPES.get(ch, ch) for ch in text)


def to_latex(table: Table) -> str:
    """A standalone ``table`` environment (plain ``tabular``, no extra packages)."""
    spec = "l" + "r" * (len(table.columns) - 1)
    out = [
        r"\begin{table}[htbp]",
        r"\centering",
        r"\caption{" + latex_escape(table.caption) + "}",
    ]
    if table.label:
        out.append(r"\label{" + table.label + "}")
    out += [r"\begin{tabular}{" + spec + "}", r"\hline"]
    out.append(" & ".join(latex_escape(c) for c in table.columns) + r" \\")
    out.append(r"\hline")
    out += [" & ".join(latex_escape(c) for c in r) + r" \\" for r in table.rows]
    out += [r"\hline", r"\end{tabular}"]
    for n in table.notes:
        out.append(r"\par\smallskip{\footnotesize " + latex_escape(n) + "}")
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"


def write_table(table: Table, stem: PathLike) -> list[Path]:
    """``stem``.md, .csv and .tex."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext, text in (("md", to_markdown(table)), ("csv", to_csv(table)), ("tex", to_latex(table))):
        p = stem.with_name(f"{stem.name}.{ext}")
        p.write_text(text)
        paths.append(p)
    return paths
