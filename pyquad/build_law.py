"""Build a C++ law into a plugin quadbench flies (docs/extending.md, "A law in C++")::

    python -P -m pyquad.build_law mylaw.cpp [more.cpp ...] [-o mylaw.so]

It runs the system C++ compiler (``$CXX``, else ``c++``, else ``g++``) with the flags of
quadbench's own module: ``-O2 -std=c++17 -shared -fPIC -fvisibility=hidden
-ffp-contract=off -DNDEBUG``, the controller headers (:func:`pyquad.get_include`) and
Eigen's (``$EIGEN3_INCLUDE_DIR``, else the system's ``/usr/include/eigen3``), and prints
the command first. ``-Wl,--no-undefined`` makes a law that calls an engine function the
headers only declare fail here, not when it loads. Extra compiler flags: ``$CXXFLAGS``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from .plugins import get_include

#: The flags every plugin is built with, those of quadbench's module where they matter
#: (standard, visibility, no fused multiply-add contraction).
FLAGS: tuple[str, ...] = (
    "-O2",
    "-std=c++17",
    "-shared",
    "-fPIC",
    "-fvisibility=hidden",
    "-ffp-contract=off",
    "-DNDEBUG",
)
_EIGEN_DIRS = ("/usr/include/eigen3", "/usr/local/include/eigen3")


class BuildError(RuntimeError):
    """The plugin cannot be built: no compiler, no Eigen, a missing source, or the
    compiler's own error."""


def find_compiler() -> str:
    """The C++ compiler to use: ``$CXX`` (a command), else ``c++``, else ``g++``."""
    given = os.environ.get("CXX", "").strip()
    candidates = [shlex.split(given)[0]] if given else ["c++", "g++"]
    for name in candidates:
        found = shutil.which(name)
        if found:
            return found
    looked = f"$CXX ({given!r})" if given else "c++, g++"
    raise BuildError(
        f"no C++ compiler found (looked for {looked}); install g++ (the compiler quadbench "
        "was built with) or set CXX"
    )


def find_eigen() -> str:
    """Eigen 3's include directory: ``$EIGEN3_INCLUDE_DIR``, else the system's."""
    given = os.environ.get("EIGEN3_INCLUDE_DIR", "").strip()
    for d in [given] if given else _EIGEN_DIRS:
        if (Path(d) / "Eigen" / "Core").is_file():
            return d
    where = f"$EIGEN3_INCLUDE_DIR ({given!r})" if given else ", ".join(_EIGEN_DIRS)
    raise BuildError(
        f"Eigen 3 headers not found (looked in {where}); install libeigen3-dev or set "
        "EIGEN3_INCLUDE_DIR"
    )


def build_command(sources: Sequence[str | Path], output: str | Path) -> list[str]:
    """The compiler command that builds ``sources`` into the plugin ``output``."""
    cmd = [find_compiler()]
    given = os.environ.get("CXX", "").strip()
    if given:
        cmd += shlex.split(given)[1:]  # e.g. CXX="ccache g++" or "g++ -m64"
    cmd += list(FLAGS)
    cmd += shlex.split(os.environ.get("CXXFLAGS", ""))
    cmd += [f"-I{get_include()}", f"-I{find_eigen()}"]
    cmd += [str(s) for s in sources]
    if sys.platform.startswith("linux"):
        cmd.append("-Wl,--no-undefined")
    cmd += ["-o", str(output)]
    return cmd


def build_law(
    sources: Sequence[str | Path], output: str | Path | None = None, *, echo: bool = True
) -> Path:
    """Compile ``sources`` (the first names the default output: ``law.cpp`` -> ``law.so``
    beside it) into a plugin; its path. BuildError with the compiler's message if it fails."""
    if not sources:
        raise BuildError("no source given; expected a .cpp file")
    for s in sources:
        if not Path(s).is_file():
            raise BuildError(f"{s}: no such source file")
    out = Path(output) if output is not None else Path(sources[0]).with_suffix(".so")
    cmd = build_command(sources, out)
    if echo:
        print(shlex.join(cmd), flush=True)
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as exc:
        raise BuildError(f"cannot run {cmd[0]}: {exc}") from None
    if done.returncode != 0:
        raise BuildError(
            f"the compiler failed (exit status {done.returncode}):\n{done.stderr.strip()}"
        )
    if done.stderr.strip():
        print(done.stderr.strip(), file=sys.stderr)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -P -m pyquad.build_law",
        description="Build a C++ control law (cpp/control/plugin.hpp) into a plugin, flown "
        "as --ctrl PLUGIN.so:NAME.",
    )
    parser.add_argument("sources", nargs="+", help="the law's .cpp file(s)")
    parser.add_argument("-o", "--output", help="the plugin to write (default: FIRST.so)")
    args = parser.parse_args(argv)
    try:
        out = build_law(args.sources, args.output)
    except BuildError as exc:
        print(f"build_law: {exc}", file=sys.stderr)
        return 1
    print(f"built {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
