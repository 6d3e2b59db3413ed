"""``quadbench map`` of this tree against the same map built from an older commit, in the
same conditions: the commit is checked out into a scratch git worktree, built into its
own virtual environment (``pip install`` there, a few minutes), and the two maps
alternate, each into a scratch --out; the ratio of the best wall times is printed, with
both maps' summary rows (stable cells and runs flown per law), which must agree: the same
work, whatever the last bits of each ITSE.

issue 20's goal ("the map at least 3x faster than today, 135 s on 2 idle cores") was set
at commit c5e86b0, whose default map is the six laws::

    python benchmarks/map_vs_commit.py                      # c5e86b0, one pair
    python benchmarks/map_vs_commit.py --commit REV --repeats 2 -- --points 21

Options after ``--`` go to both maps; the laws default to the six of c5e86b0's map.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SIX = ("pid", "bsc", "ibsc", "smc", "ismc", "geo")


def build(repo: Path, commit: str, where: Path) -> Path:
    """The commit's ``quadbench`` executable, built in ``where`` (worktree and venv)."""
    tree = where / "tree"
    subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", str(tree), commit],
                   check=True, stdout=subprocess.DEVNULL)  # fmt: skip
    venv = where / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run([*pip, "scikit-build-core", "pybind11"], check=True)
    print(f"building {commit} (a few minutes) ...", flush=True)
    subprocess.run([*pip, "--no-build-isolation", str(tree)], check=True)
    return venv / "bin" / "quadbench"


def run_map(exe: list[str], out: Path, extra: list[str]) -> float:
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    subprocess.run([*exe, "map", "--no-progress", "--out", str(out), *extra], check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - t0


def work(out: Path) -> list[tuple[str, str, str]]:
    """Per law: stable cells and runs flown (map_summary.csv), the map's work."""
    with open(out / "map_summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [(r["controller"], r["stable_cells"], r["runs"]) for r in rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", default="c5e86b0", help="the older commit (default c5e86b0)")
    ap.add_argument("--repeats", type=int, default=1, help="old/new pairs (default 1)")
    ap.add_argument("extra", nargs="*", help="options passed on to both maps")
    a = ap.parse_args()
    repo = Path(__file__).resolve().parent.parent
    extra = a.extra if any(x == "--ctrl" for x in a.extra) else [
        *a.extra, *(v for c in SIX for v in ("--ctrl", c))]  # fmt: skip
    times: dict[str, list[float]] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        exes = {"old": [str(build(repo, a.commit, Path(tmp)))],
                "new": [sys.executable, "-P", "-m", "quadbench_cli.main"]}  # fmt: skip
        try:
            for i in range(a.repeats):
                order = ("old", "new") if i % 2 == 0 else ("new", "old")
                outs = {}
                for k in order:
                    outs[k] = Path(tmp) / f"{k}{i}"
                    times[k].append(run_map(exes[k], outs[k], extra))
                    print(f"{k}: run {i}: {times[k][-1]:7.1f} s", flush=True)
                same = work(outs["old"]) == work(outs["new"])
                print(f"pair {i}: the same work (stable cells, runs flown): {same}", flush=True)
                if not same:
                    sys.exit(f"the maps differ in work: {work(outs['old'])} {work(outs['new'])}")
        finally:
            subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force",
                            str(Path(tmp) / "tree")], check=False)  # fmt: skip
    old, new = min(times["old"]), min(times["new"])
    print(
        f"quadbench map {' '.join(extra)}: {a.commit} {old:.1f} s, this tree {new:.1f} s, "
        f"ratio {old / new:.2f}"
    )


if __name__ == "__main__":
    main()
