"""Tables, JSON and report of the optimizer study (``quadbench study report``).

``write_optstudy`` writes into ``out_dir``: ``summary`` and ``pairwise`` (.md, .csv, .tex),
``study.json`` (the definition, provenance and every figure of the tables), ``report.md``,
and, per controller, ``convergence_<c>``, ``runtime_<c>``, ``finals_<c>`` (.png, .pdf).
The tables hold no wall time or path, so two studies with the same runs give the same
tables; the provenance (database, runs, version, wall time) is in report.md and study.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Union

from ..fileio import atomic_write_bytes, dumps_json, moved, staged_directory
from ..names import controller_label
from ..results.optstudy import ALPHA, TABLE_DELTAS, OptStudyResult
from .tables import Table, _num, to_markdown, write_table

PathLike = Union[str, Path]


def case_words(definition: dict[str, Any]) -> str:
    """The study's case in words: scenario(s), rotor cap, budget, population."""
    limit = definition.get("max_rotor_speed")
    cap = "no rotor cap" if limit is None else f"rotors capped at {limit:g} rad/s"
    if limit is None:  # the scenario files' own caps apply
        from ..scenarios import load_scenario

        caps = sorted(
            {c for s in definition["scenario"] if (c := _file_cap(load_scenario, s)) is not None}
        )
        if caps:
            cap = "rotors capped by the scenario at " + "/".join(f"{c:g}" for c in caps) + " rad/s"
    return (
        f"{'+'.join(Path(s).name for s in definition['scenario'])}, {cap}, budget "
        f"{definition['budget']} evaluations, population {definition['population']}"
    )


def _file_cap(load: Any, scenario: str) -> float | None:
    try:
        return load(scenario).data["plant"]["max_rotor_speed"]
    except (OSError, ValueError):  # a scenario file no longer there: say nothing of it
        return None


def _target_cell(success: float, evals: float | None) -> str:
    pct = f"{100 * success:.0f} %"
    return pct if evals is None else f"{pct} @ {evals:.0f}"


def summary_table(result: OptStudyResult) -> Table:
    rows, raw = [], []
    for cs in result.controllers:
        for s in cs.summaries:
            rows.append(
                (
                    cs.controller.upper(),
                    s.optimizer,
                    str(s.runs),
                    _num(s.median),
                    _num(s.iqr),
                    _num(s.best),
                    _num(s.worst),
                    *(_target_cell(a, e) for a, e in zip(s.success, s.median_evals)),
                )  # fmt: skip
            )
            raw.append(
                (
                    cs.controller,
                    s.optimizer,
                    s.runs,
                    s.median,
                    s.q25,
                    s.q75,
                    s.best,
                    s.worst,
                    cs.best_cost,
                    *s.success,
                    *s.median_evals,
                )  # fmt: skip
            )
    d_cols = tuple(f"f*(1+{d:g})" for d in TABLE_DELTAS)
    return Table(
        f"Final best cost over seeds, {case_words(result.definition)}",
        ("Controller", "Optimizer", "Runs", "Median", "IQR", "Best", "Worst", *d_cols),
        tuple(rows),
        (
            "controller",
            "optimizer",
            "runs",
            "median",
            "q25",
            "q75",
            "best",
            "worst",
            "f_star",
            *(f"success_{d:g}" for d in TABLE_DELTAS),
            *(f"median_evals_{d:g}" for d in TABLE_DELTAS),
        ),  # fmt: skip
        tuple(raw),
        (
            "f* is the best cost any run of the controller found. A column f*(1+d) gives the "
            "share of runs whose best cost reached f*(1+d) and, after @, the median number of "
            "evaluations those runs needed.",
        ),
        label="tab:optimizer-summary",
    )


def pairwise_table(result: OptStudyResult) -> Table:
    rows, raw = [], []
    for cs in result.controllers:
        for c in cs.comparisons:
            rows.append(
                (
                    cs.controller.upper(),
                    f"{c.a} vs {c.b}",
                    f"{c.u:g}",
                    f"{c.p:.3g}",
                    f"{c.p_holm:.3g}",
                    f"{c.a12:.2f}",
                    c.verdict,
                )  # fmt: skip
            )
            raw.append((cs.controller, c.a, c.b, c.u, c.p, c.p_holm, c.a12, c.verdict))
    return Table(
        f"Pairwise comparison of the final costs, {case_words(result.definition)}",
        ("Controller", "A vs B", "U", "p", "p (Holm)", "A12", f"At {100 * ALPHA:g} %"),
        tuple(rows),
        ("controller", "a", "b", "u", "p", "p_holm", "a12", "verdict"),
        tuple(raw),
        (
            "Two-sided Mann-Whitney U test (U of A) of the final costs; p-values corrected "
            "by Holm's method over the pairs of each controller. A12 = P(cost of A < cost of "
            "B) + P(equal)/2 (Vargha-Delaney): above 0.5 A tends to find lower costs. 'A "
            f"better': Holm-corrected p < {ALPHA:g} and A12 > 0.5.",
        ),
        label="tab:optimizer-pairwise",
    )


def result_dict(result: OptStudyResult) -> dict[str, Any]:
    return {
        "kind": "optimizer-study",
        "definition": result.definition,
        "provenance": result.provenance,
        "controllers": [
            {
                "controller": cs.controller,
                "f_star": cs.best_cost,
                "summaries": [s.__dict__ for s in cs.summaries],
                "comparisons": [{**c.__dict__, "verdict": c.verdict} for c in cs.comparisons],
                "finals": {o: list(v) for o, v in cs.finals.items()},
            }
            for cs in result.controllers
        ],
    }


def _report(result: OptStudyResult, figures: bool) -> str:
    prov = result.provenance
    out = [
        "# Optimizer study",
        "",
        f"Case: {case_words(result.definition)}.",
        "",
        f"Database: `{prov.get('database')}`; runs included: {prov.get('runs')}; "
        f"quadbench {prov.get('version')}; summed wall time of the runs: "
        f"{prov.get('run_wall_time', 0.0):.0f} s.",
        "",
        to_markdown(summary_table(result)),
        to_markdown(pairwise_table(result)),
    ]
    if figures:
        for cs in result.controllers:
            c = controller_label(cs.controller)
            out += [f"![convergence]({'convergence_' + c}.png) ![runtime](runtime_{c}.png) "
                    f"![finals](finals_{c}.png)", ""]  # fmt: skip
    return "\n".join(out)


def write_optstudy(
    result: OptStudyResult, out_dir: PathLike, *, figures: bool = True
) -> list[Path]:
    """Every table, the JSON, the report and (with ``figures``) the figures, renamed into
    ``out_dir`` together."""
    out = Path(out_dir)
    case = ", ".join(case_words(result.definition).split(", ")[:2])
    with staged_directory(out) as stage:
        paths = write_table(summary_table(result), stage / "summary")
        paths += write_table(pairwise_table(result), stage / "pairwise")
        text = dumps_json(result_dict(result), indent=1) + "\n"
        paths.append(atomic_write_bytes(stage / "study.json", text.encode()))
        paths.append(atomic_write_bytes(stage / "report.md", _report(result, figures).encode()))
        if figures:
            from .study_figures import convergence_figure, finals_figure, runtime_figure

            for cs in result.controllers:
                c = controller_label(cs.controller)
                paths += convergence_figure(cs, stage / f"convergence_{c}", case)
                paths += runtime_figure(cs, stage / f"runtime_{c}", case)
                paths += finals_figure(cs, stage / f"finals_{c}", case)
    return moved(paths, stage, out)
