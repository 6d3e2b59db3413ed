"""Result files: the stems of every output, the writers of a study's tables and figures
under ``--out``, and JSON save/load (including the results committed in the package)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Union

from ..fileio import atomic_write_bytes, dumps_json, moved, staged_directory
from ..names import controller_label
from ..results import MonteCarloResult, ScenarioResult
from ..safe_read import MAX_RESULT_BYTES, read_json
from . import tables

PathLike = Union[str, Path]

#: Output file stems under --out, per experiment.
STEMS = {"nominal": "table3_nominal", "robust": "table4_robust", "montecarlo": "montecarlo"}
FIGURE_STEMS = {
    "nominal": "figure4_nominal",
    "robust": "figure5_robust",
    "montecarlo": "montecarlo_boxplot",
}


def save_json(result: ScenarioResult | MonteCarloResult, path: PathLike) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = dumps_json(result.as_dict(), indent=2) + "\n"  # non-finite numbers as strings
    return atomic_write_bytes(p, text.encode())


def load_result(path: PathLike) -> ScenarioResult | MonteCarloResult:
    """A scenario or Monte Carlo result JSON back (ValueError naming the file if it is not
    one)."""
    d = read_json(path, what="result file", max_bytes=MAX_RESULT_BYTES)  # FileReadError
    try:
        if not isinstance(d, dict):
            raise ValueError("not a JSON object")
        if d.get("kind") == "montecarlo":
            return MonteCarloResult.from_dict(d)
        return ScenarioResult.from_dict(d)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path}: not a result file ({type(exc).__name__}: {exc})") from None


def committed_result(name: str) -> ScenarioResult | MonteCarloResult:
    """A reference result committed in the package (``pyquad/data/results``), made by
    ``quadbench nominal``, ``robustness`` or ``montecarlo`` on the shipped tuned gains:
    ``name`` is "nominal", "robust" or "montecarlo"."""
    if name not in STEMS:
        raise ValueError(f"name: unknown result {name!r}; allowed: {', '.join(STEMS)}")
    ref = resources.files("pyquad") / "data" / "results" / f"{STEMS[name]}.json"
    if not ref.is_file():
        raise ValueError(f"no committed result {name!r} (pyquad/data/results/{STEMS[name]}.json)")
    d = read_json(Path(str(ref)), what="committed result", max_bytes=MAX_RESULT_BYTES)
    if d.get("kind") == "montecarlo":
        return MonteCarloResult.from_dict(d)
    return ScenarioResult.from_dict(d)


def write_scenario(
    result: ScenarioResult, out_dir: PathLike, *, figures: bool = True, per_controller: bool = True
) -> list[Path]:
    """Table (md, csv, tex, json) and, with ``figures``, the overlay and per-controller
    figures (png, pdf) of a scenario result into ``out_dir``: all written into a staging
    directory first and renamed into place together, so a failure changes no file."""
    out = Path(out_dir)
    stem, fstem, rstem = result_stems(result)
    with staged_directory(out) as stage:
        paths = tables.write_table(tables.scenario_table(result), stage / stem)
        paths.append(save_json(result, stage / f"{stem}.json"))
        if figures and result.runs:
            from . import figures as figs  # matplotlib only when figures are drawn

            paths += figs.overlay_figure(result.runs, stage / fstem, title=_figure_title(result))
            for c, res in result.runs.items() if per_controller else ():
                name = f"{rstem}_{controller_label(c)}"
                paths += figs.controller_figure(res, stage / "runs" / name)
    return moved(paths, stage, out)


def _limit_suffix(max_rotor_speed: float | None) -> str:
    return "" if max_rotor_speed is None else "_limited"


def result_stems(result: ScenarioResult) -> tuple[str, str, str]:
    """File stems of a scenario result: table, overlay figure, per-controller figures."""
    suffix = _limit_suffix(result.max_rotor_speed)
    return (
        STEMS.get(result.scenario, f"table_{result.scenario}") + suffix,
        FIGURE_STEMS.get(result.scenario, f"figure_{result.scenario}") + suffix,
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
    """Table (md, csv, tex, json) and, with ``figures``, the box plot of a Monte Carlo
    result into ``out_dir``, renamed into place together (as ``write_scenario``)."""
    out = Path(out_dir)
    stem, fstem = montecarlo_stems(result)
    with staged_directory(out) as stage:
        paths = tables.write_table(tables.montecarlo_table(result), stage / stem)
        paths.append(save_json(result, stage / f"{stem}.json"))
        if figures:
            from . import figures as figs  # matplotlib only when figures are drawn

            paths += figs.boxplot_figure(result, stage / fstem)
    return moved(paths, stage, out)
