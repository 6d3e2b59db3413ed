"""Every field of a Pareto checkpoint checked before a resume (after its digest, which
``read_checkpoint`` checks first), as ``pyquad.tuning.validate`` checks the tuning
checkpoint's: a re-signed checkpoint with an edited field is refused naming the field.

Most of the state is redundant, and the redundancy is checked: the archive (every point
evaluated: gains within the bounds, raw objectives, violation, generation) determines the
history row of every generation (evaluations, front size, best ITSE, feasible points) and
every population member's objectives and violation (a population member is an archive
row, its objectives the archive's raw ones as the search sees them); the ranks are those
non-dominated sorting gives the feasible members, infeasible members have none; a ranked
member's crowding distance is a number >= 0 (infinite at a front's ends). What no check
can tell without flying the run again is a crowding distance changed to another number.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from ..optim.nsga import STATE_ARRAYS, nondominated
from ..tuning.errors import CheckpointError

TOP_KEYS = frozenset(
    {"format", "version", "settings", "resumable", "generation", "history", "evaluations",
     "wall_time", "optimizer_state", "package_version", "arrays_sha256"}
)  # fmt: skip
ARCHIVE = ("archive_x", "archive_f", "archive_cv", "archive_gen")
HISTORY_KEYS = ("generation", "evaluations", "front", "best_itse", "feasible")
Searched = Optional[Callable[[np.ndarray], np.ndarray]]
_HINT = "delete the run directory or choose another --out to start afresh"


class _Refuse:
    def __init__(self, path: Path) -> None:
        self.path = path

    def __call__(self, field: str, value: Any, allowed: str) -> CheckpointError:
        text = repr(value)
        text = text if len(text) <= 70 else text[:67] + "..."
        return CheckpointError(
            f"{self.path}: corrupt checkpoint (field {field}: {text} is not allowed; allowed: "
            f"{allowed}); {_HINT}"
        )


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def front_indices(x_f: np.ndarray, cv: np.ndarray) -> np.ndarray:
    """Rows on the front: feasible, non-dominated in the raw objectives ``x_f``, one per
    distinct objective vector, sorted by the second objective."""
    feasible = np.flatnonzero(cv == 0)
    idx = feasible[nondominated(x_f[feasible])]
    return idx[np.lexsort((x_f[idx, 0], x_f[idx, 1]))]


def search_objectives(raw: np.ndarray) -> np.ndarray:
    """The raw objectives (ITSE, effort) as the search minimises them (``pareto``): their
    log10, a non-finite one (an infeasible run's, which its violation ranks) as 1e300."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log10(np.maximum(raw, 1e-300))
    return np.where(np.isfinite(s), s, 1e300)


def _array(refuse: _Refuse, arrays: dict, name: str, shape: tuple, kind: str) -> np.ndarray:
    a = arrays[name]
    if a.dtype.kind not in kind or a.shape != shape:
        raise refuse(f"checkpoint.npz:{name}", f"{a.dtype} {a.shape}", f"{kind} {shape}")
    return a


def check_archive(refuse: _Refuse, arrays: dict, bounds: tuple, g: int, population: int):
    """The archive's arrays: shapes, gains finite within ``bounds``, objectives not NaN,
    violations in [0, 2] (0 = stable, then finite objectives), generations 0..g-1 in order,
    at most a population each."""
    lower, upper = bounds
    n = len(arrays["archive_cv"])
    x = _array(refuse, arrays, "archive_x", (n, lower.size), "f")
    f = _array(refuse, arrays, "archive_f", (n, 2), "f")
    cv = _array(refuse, arrays, "archive_cv", (n,), "f")
    gen = _array(refuse, arrays, "archive_gen", (n,), "iu")
    if not (np.all(np.isfinite(x)) and np.all(x >= lower) and np.all(x <= upper)):
        raise refuse("checkpoint.npz:archive_x", "values", "finite gains within the bounds")
    if np.any(np.isnan(f)):
        raise refuse("checkpoint.npz:archive_f", "NaN", "numbers")
    if not (np.all(np.isfinite(cv)) and np.all((cv >= 0) & (cv <= 2))):
        raise refuse("checkpoint.npz:archive_cv", "values", "violations in [0, 2]")
    if not np.all(np.isfinite(f[cv == 0])) or np.any(f[cv == 0] < 0):
        raise refuse("checkpoint.npz:archive_f", "a stable point's values", "finite, >= 0")
    if n and (gen.min() < 0 or gen.max() >= g or np.any(np.diff(gen) < 0)):
        raise refuse("checkpoint.npz:archive_gen", "values", f"0..{g - 1}, in order")
    counts = np.bincount(gen, minlength=g) if n else np.zeros(g, int)
    if np.any(counts < 1) or np.any(counts > population):
        raise refuse("checkpoint.npz:archive_gen", counts.tolist(), f"1 to {population} a gen")
    return x, f, cv, gen


def check_history(refuse: _Refuse, history: Any, archive: tuple, g: int) -> None:
    """One row per generation, each what the archive up to that generation gives."""
    _, f, cv, gen = archive
    if not isinstance(history, list) or len(history) != g:
        n = len(history) if isinstance(history, list) else type(history).__name__
        raise refuse("history", f"{n} rows", f"{g} rows, one per generation done")
    for i, row in enumerate(history):
        upto = gen <= i
        front = front_indices(f[upto], cv[upto])
        best = float(f[upto][front, 0].min()) if len(front) else None
        want = {
            "generation": i,
            "evaluations": int(upto.sum()),
            "front": len(front),
            "best_itse": best,
            "feasible": int(np.sum((gen == i) & (cv == 0))),
        }
        if not isinstance(row, dict) or set(row) != set(HISTORY_KEYS):
            raise refuse(f"history[{i}]", row, f"an object of {', '.join(HISTORY_KEYS)}")
        for k in HISTORY_KEYS:
            v = row[k]
            if type(v) is not type(want[k]) or v != want[k]:
                raise refuse(f"history[{i}].{k}", v, f"the archive's {want[k]!r}")


def check_population(
    refuse: _Refuse, arrays: dict, archive: tuple, population: int, searched: Searched
) -> None:
    """X, F, CV rows of the archive (F the archive's raw objectives as ``searched`` turns
    them into the search's, if given; finite otherwise); rank the
    non-dominated sorting of the feasible members (none for the infeasible); crowding of
    a ranked member a number >= 0."""
    ax, af, acv, _ = archive
    k = len(arrays["CV"])
    if not 1 <= k <= population:
        raise refuse("checkpoint.npz:CV", f"{k} members", f"1 to {population} members")
    x = _array(refuse, arrays, "X", (k, ax.shape[1]), "f")
    f = _array(refuse, arrays, "F", (k, 2), "f")
    cv = _array(refuse, arrays, "CV", (k,), "f")
    rank = _array(refuse, arrays, "rank", (k,), "f")
    crowding = _array(refuse, arrays, "crowding", (k,), "f")
    if not np.all(np.isfinite(f)):
        raise refuse("checkpoint.npz:F", "non-finite values", "finite numbers")
    sf = searched(af) if searched is not None else None
    for i in range(k):
        same = np.all(ax == x[i], axis=1) & (acv == cv[i])
        if sf is not None:
            same &= np.all(sf == f[i], axis=1)
        if not np.any(same):
            raise refuse(f"checkpoint.npz:X[{i}]/F[{i}]/CV[{i}]", "a point", "an archive row")
    feasible = cv == 0
    if np.any(np.isfinite(rank[~feasible])) or np.any(~np.isfinite(rank[feasible])):
        raise refuse("checkpoint.npz:rank", rank.tolist(), "a rank for each feasible member")
    if np.any(feasible):
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        want = np.full(k, np.nan)
        for r, members in enumerate(NonDominatedSorting().do(f[feasible])):
            want[np.flatnonzero(feasible)[members]] = r
        if not np.array_equal(rank[feasible], want[feasible]):
            raise refuse("checkpoint.npz:rank", rank.tolist(), f"{want.tolist()}")
        c = crowding[feasible]
        if np.any(np.isnan(c)) or np.any(c < 0):
            raise refuse("checkpoint.npz:crowding", c.tolist(), "numbers >= 0 (inf at ends)")


def validate(
    path: Path,
    doc: dict,
    arrays: dict,
    settings: dict,
    shape: tuple[np.ndarray, np.ndarray, int],
    generations: int,
    searched: Searched = None,
) -> None:
    """CheckpointError naming the field unless ``doc`` and ``arrays`` (the checkpoint's
    JSON without its digest, and its arrays) are a state of the run ``settings`` describe
    (``shape``: the gains' bounds and the population; ``searched``: raw objectives to the
    search's, as the run computes them, or None if unknown)."""
    refuse = _Refuse(path)
    if set(doc) != TOP_KEYS:
        raise refuse("checkpoint", sorted(set(doc) ^ TOP_KEYS), f"exactly {sorted(TOP_KEYS)}")
    saved = doc["settings"]
    if not isinstance(saved, dict) or set(saved) != set(settings):
        raise refuse("settings", saved, "the run's settings")
    if not _is_int(saved["generations"]) or saved["generations"] < 0:
        raise refuse("settings.generations", saved["generations"], "an integer >= 0")
    if doc["resumable"] is not True:
        raise refuse("resumable", doc["resumable"], "true")
    g = doc["generation"]
    if not (_is_int(g) and 0 <= g <= max(generations, saved["generations"]) + 1):
        raise refuse("generation", g, "an integer from 0 to generations + 1")
    if doc["optimizer_state"] != {"generation": g} or not _is_int(
        doc["optimizer_state"]["generation"]
    ):
        raise refuse("optimizer_state", doc["optimizer_state"], f'{{"generation": {g}}}')
    w = doc["wall_time"]
    if not (isinstance(w, (int, float)) and not isinstance(w, bool) and math.isfinite(w)) or w < 0:
        raise refuse("wall_time", w, "a finite number >= 0")
    if not isinstance(doc["package_version"], str):
        raise refuse("package_version", doc["package_version"], "a version string")
    names = set(ARCHIVE) | (set(STATE_ARRAYS) if g else set())
    if set(arrays) != names:
        raise refuse("checkpoint.npz", sorted(arrays), f"the arrays {sorted(names)}")
    lower, upper, population = shape
    archive = check_archive(refuse, arrays, (lower, upper), g, population)
    if not (_is_int(doc["evaluations"]) and doc["evaluations"] == len(archive[2])):
        raise refuse("evaluations", doc["evaluations"], f"the archive's {len(archive[2])}")
    check_history(refuse, doc["history"], archive, g)
    if g:
        check_population(refuse, arrays, archive, population, searched)
