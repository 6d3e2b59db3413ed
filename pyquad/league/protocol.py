"""A league protocol: how every law is tuned and on which held-out flights it is judged.

A protocol is a TOML file (docs/league.md gives the schema, units and defaults):

- ``name``, ``description``;
- ``[tuning]``: ``flights`` (the training flights: a list of ``{scenario, seeds}``; the
  tuning cost is their mean), ``optimizer``, ``budget`` (evaluations per tuning),
  ``population``, ``tuner_seeds`` (a count: seeds 0..K-1, or a list), ``max_effort``;
- ``[[test]]``: the held-out flights, each ``name``, ``scenario`` and ``seeds`` (a count:
  the first that no training flight of that scenario uses; or a list), never a training
  (scenario, seed) pair unless the test says ``training_flight = true`` (the ``paper``
  protocol, whose tables judge the flight the laws were tuned on);
- ``[metrics]``: ``rank`` (the per-flight figure of the score), ``failure_error`` (m),
  ``cvar_alpha``.

A scenario is a built-in name or a file, a relative path read from the protocol's folder.
Everything is checked when the file is read, before anything runs: ProtocolError names the
file, the key and the value and says what is allowed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Union

from ..digests import value_digest
from ..safe_read import FileReadError, check_regular_file, read_bytes, read_text, read_toml
from ..scenarios import ScenarioError, load_scenario, scenario_path

PathLike = Union[str, Path]

MAX_PROTOCOL_BYTES = 256 * 1024
MAX_SEEDS = 1000
MAX_SEED = 2**32 - 1
MAX_TESTS = 200
MAX_BUDGET = 10_000_000
#: what a flight can be ranked by (docs/league.md, "The score")
RANK_METRICS = ("rmse", "max_error", "itse")

_TOP = ("name", "description", "tuning", "test", "metrics")
_TUNING = ("flights", "optimizer", "budget", "population", "tuner_seeds", "max_effort")
_FLIGHT = ("scenario", "seeds")
_TEST = ("name", "scenario", "seeds", "training_flight")
_METRICS = ("rank", "failure_error", "cvar_alpha")


class ProtocolError(ValueError):
    """A protocol that cannot be used: the message names the file, key and value."""


@dataclass(frozen=True)
class Flight:
    """A scenario flown with each of its seeds. ``scenario``: the built-in name or the
    file's resolved path; ``label``: as the protocol wrote it."""

    label: str
    scenario: str
    seeds: tuple[int, ...]

    def pairs(self) -> tuple[tuple[str, int], ...]:
        return tuple((self.scenario, s) for s in self.seeds)


@dataclass(frozen=True)
class TestSet:
    """One held-out condition: ``name``, its flights' scenario and seeds."""

    name: str
    flight: Flight
    training_flight: bool = False


@dataclass(frozen=True)
class Protocol:
    name: str
    description: str
    source: str  # the file
    text_digest: str  # SHA-256 of the file's bytes
    training: tuple[Flight, ...]
    optimizer: str
    budget: int
    population: int
    tuner_seeds: tuple[int, ...]
    max_effort: Mapping[str, float] | None
    tests: tuple[TestSet, ...]
    rank: str
    failure_error: float
    cvar_alpha: float

    def __repr__(self) -> str:
        return (
            f"Protocol({self.name}: {len(self.training)} training scenarios, "
            f"{self.budget} evaluations x {len(self.tuner_seeds)} tuner seeds, "
            f"{len(self.tests)} tests)"
        )

    def training_pairs(self) -> tuple[tuple[str, int], ...]:
        return tuple(p for f in self.training for p in f.pairs())

    def with_budget(self, *, budget: int, population: int, tuner_seeds: int, test_seeds: int):
        """The same protocol on a smaller budget (``--budget quick``): fewer evaluations,
        tuner seeds and test seeds (each test keeps its first ``test_seeds``)."""
        from dataclasses import replace

        tests = tuple(
            replace(t, flight=replace(t.flight, seeds=t.flight.seeds[:test_seeds]))
            for t in self.tests
        )
        return replace(
            self,
            budget=budget,
            population=population,
            tuner_seeds=self.tuner_seeds[:tuner_seeds],
            tests=tests,
        )

    def definition(self) -> dict[str, Any]:
        """What a league database matches: every setting that changes a result."""
        return {
            "protocol": self.name,
            "training": [
                {"scenario": f.label, "digest": scenario_digest(f.scenario), "seeds": list(f.seeds)}
                for f in self.training
            ],
            "optimizer": self.optimizer,
            "budget": self.budget,
            "population": self.population,
            "max_effort": None if not self.max_effort else dict(self.max_effort),
            "rank": self.rank,
            "failure_error": self.failure_error,
            "cvar_alpha": self.cvar_alpha,
        }


def builtin_dir() -> Path:
    return Path(str(resources.files("pyquad") / "data" / "protocols"))


def builtin_protocols() -> dict[str, str]:
    """Shipped name -> its one-line description."""
    out = {}
    for path in sorted(builtin_dir().glob("*.toml")):
        try:
            out[path.stem] = load_protocol(path).description
        except ProtocolError as exc:  # a broken shipped file is a bug: say so where it shows
            out[path.stem] = f"(unreadable: {exc})"
    return out


def protocol_path(name_or_path: PathLike) -> Path:
    text = str(name_or_path)
    builtin = builtin_dir() / f"{text}.toml"
    if "/" not in text and not text.endswith(".toml") and builtin.is_file():
        return builtin
    path = Path(text)
    try:
        if check_regular_file(path, "protocol file"):
            return path
    except FileReadError as exc:
        raise ProtocolError(str(exc)) from None
    names = ", ".join(p.stem for p in sorted(builtin_dir().glob("*.toml")))
    raise ProtocolError(
        f"protocol: unknown name {text!r}; allowed: a shipped protocol ({names}) or the path "
        "of a protocol file"
    )


def protocol_text(name_or_path: PathLike) -> str:
    try:
        return read_text(
            protocol_path(name_or_path), what="protocol file", max_bytes=MAX_PROTOCOL_BYTES
        )
    except FileReadError as exc:
        raise ProtocolError(str(exc)) from None


def scenario_digest(scenario: str) -> str:
    """SHA-256 of a scenario's validated content (its name and description aside): two
    files that fly alike have the same digest, an edited one another."""
    data = dict(load_scenario(scenario).data)
    data.pop("name", None)
    data.pop("description", None)
    return value_digest(data)


def load_protocol(name_or_path: PathLike) -> Protocol:
    """The protocol of a shipped name or a file, every value checked (ProtocolError)."""
    path = protocol_path(name_or_path)
    try:
        raw = read_toml(path, what="protocol file", max_bytes=MAX_PROTOCOL_BYTES)
        raw_bytes = read_bytes(path, what="protocol file", max_bytes=MAX_PROTOCOL_BYTES)
    except FileReadError as exc:
        raise ProtocolError(str(exc)) from None
    return _build(raw, path, hashlib.sha256(raw_bytes).hexdigest())


# ---------------------------------------------------------------------- checks
class _Checker:
    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, value: Any, allowed: str) -> ProtocolError:
        return ProtocolError(f"{self.path}: {key} = {value!r} is not allowed; allowed: {allowed}")

    def table(self, key: str, value: Any, keys: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, value, "a table")
        for k in value:
            if k not in keys:
                where = f"{key}.{k}" if key else k
                raise ProtocolError(
                    f"{self.path}: unknown key {where!r}; allowed: {', '.join(keys)}"
                )
        return value

    def text(self, key: str, value: Any, *, empty: bool = False) -> str:
        if not isinstance(value, str) or (not empty and not value.strip()) or len(value) > 500:
            raise self.fail(key, value, "a text of 1 to 500 characters")
        return value

    def integer(self, key: str, value: Any, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise self.fail(key, value, f"an integer {lo} .. {hi}")
        return value

    def real(self, key: str, value: Any, lo: float, hi: float) -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not lo < float(value) <= hi:
            raise self.fail(key, value, f"a number > {lo:g} and <= {hi:g}")
        return float(value)

    def scenario(self, key: str, value: Any) -> tuple[str, str]:
        label = self.text(key, value)
        ref = label
        if "/" in label or label.endswith(".toml"):  # a file, read from the protocol's folder
            p = Path(label)
            ref = str((p if p.is_absolute() else self.path.parent / p).resolve())
        try:
            scenario_path(ref)
            load_scenario(ref)
        except ScenarioError as exc:
            raise ProtocolError(f"{self.path}: {key} = {label!r}: {exc}") from None
        return label, ref

    def seed_list(self, key: str, value: Any, taken: set[int]) -> tuple[int, ...]:
        """A count (the first seeds not in ``taken``) or a list of distinct seeds."""
        if isinstance(value, int) and not isinstance(value, bool):
            n = self.integer(key, value, 1, MAX_SEEDS)
            out, s = [], 0
            while len(out) < n:
                if s not in taken:
                    out.append(s)
                s += 1
            return tuple(out)
        if not isinstance(value, list) or not value or len(value) > MAX_SEEDS:
            raise self.fail(key, value, f"a count 1 .. {MAX_SEEDS} or a list of distinct seeds")
        for s in value:
            self.integer(key, s, 0, MAX_SEED)
        if len(set(value)) != len(value):
            raise self.fail(key, value, "distinct seeds")
        return tuple(value)


def _training_flights(c: _Checker, path: Path, flights_raw: Any) -> list[Flight]:
    """[tuning].flights: 1 to 20 {scenario, seeds} tables, each scenario once."""
    if not isinstance(flights_raw, list) or not flights_raw or len(flights_raw) > 20:
        raise c.fail("tuning.flights", flights_raw, "a list of 1 to 20 {scenario, seeds} tables")
    training: list[Flight] = []
    for i, f in enumerate(flights_raw):
        key = f"tuning.flights[{i}]"
        c.table(key, f, _FLIGHT)
        if "scenario" not in f:
            raise ProtocolError(f"{path}: {key} has no scenario; allowed: a name or a file")
        label, ref = c.scenario(f"{key}.scenario", f["scenario"])
        seeds = c.seed_list(f"{key}.seeds", f.get("seeds", [0]), set())
        if any(t.scenario == ref for t in training):
            raise c.fail(f"{key}.scenario", label, "each training scenario once (give it seeds)")
        training.append(Flight(label, ref, seeds))
    return training


def _test_sets(c: _Checker, path: Path, tests_raw: Any, training: list[Flight]) -> list[TestSet]:
    """The [[test]] tables: each named once, none repeating a training (scenario, seed)
    pair unless it is marked training_flight."""
    if not isinstance(tests_raw, list) or not tests_raw or len(tests_raw) > MAX_TESTS:
        raise c.fail("test", tests_raw, f"1 to {MAX_TESTS} [[test]] tables")
    train_pairs = {p for f in training for p in f.pairs()}
    tests: list[TestSet] = []
    for i, t in enumerate(tests_raw):
        key = f"test[{i}]"
        c.table(key, t, _TEST)
        for need in ("name", "scenario"):
            if need not in t:
                raise ProtocolError(f"{path}: {key} has no {need}; allowed: see docs/league.md")
        tname = c.text(f"{key}.name", t["name"])
        if any(x.name == tname for x in tests):
            raise c.fail(f"{key}.name", tname, "a name no other test has")
        label, ref = c.scenario(f"{key}.scenario", t["scenario"])
        training_flight = t.get("training_flight", False)
        if not isinstance(training_flight, bool):
            raise c.fail(f"{key}.training_flight", training_flight, "true or false")
        taken = set() if training_flight else {s for sc, s in train_pairs if sc == ref}
        seeds = c.seed_list(f"{key}.seeds", t.get("seeds", 10), taken)
        repeated = [s for s in seeds if (ref, s) in train_pairs]
        if repeated and not training_flight:
            raise ProtocolError(
                f"{path}: {key} ({tname!r}) repeats the training flight ({label!r}, seed "
                f"{repeated[0]}); allowed: held-out seeds, or training_flight = true to judge "
                "the training flight itself"
            )
        tests.append(TestSet(tname, Flight(label, ref, seeds), training_flight))
    return tests


def _build(raw: dict[str, Any], path: Path, digest: str) -> Protocol:
    from ..optim import OPTIMIZERS
    from ..tuning.effort import parse_max_effort
    from ..tuning.errors import TuningError

    c = _Checker(path)
    c.table("", raw, _TOP)
    name = c.text("name", raw.get("name", path.stem))
    description = c.text("description", raw.get("description", ""), empty=True)
    if "tuning" not in raw:
        raise ProtocolError(f"{path}: missing [tuning]; allowed: see docs/league.md")
    tuning = c.table("tuning", raw["tuning"], _TUNING)
    training = _training_flights(c, path, tuning.get("flights"))
    optimizer = tuning.get("optimizer", "fpa-ga")
    if optimizer not in OPTIMIZERS:
        raise c.fail("tuning.optimizer", optimizer, ", ".join(OPTIMIZERS))
    population = c.integer("tuning.population", tuning.get("population", 80), 5, 10_000)
    budget = c.integer("tuning.budget", tuning.get("budget", 20_000), 2 * population, MAX_BUDGET)
    if budget % population:
        raise c.fail("tuning.budget", budget, f"a multiple of the population ({population})")
    tuner_seeds = c.seed_list("tuning.tuner_seeds", tuning.get("tuner_seeds", 10), set())
    try:
        max_effort = parse_max_effort(tuning.get("max_effort"))
    except TuningError as exc:
        raise ProtocolError(f"{path}: tuning.{exc}") from None

    tests = _test_sets(c, path, raw.get("test"), training)
    metrics = c.table("metrics", raw.get("metrics", {}), _METRICS)
    rank = metrics.get("rank", "rmse")
    if rank not in RANK_METRICS:
        raise c.fail("metrics.rank", rank, ", ".join(RANK_METRICS))
    failure_error = c.real("metrics.failure_error", metrics.get("failure_error", 2.0), 0.0, 1e3)
    cvar_alpha = c.real("metrics.cvar_alpha", metrics.get("cvar_alpha", 0.5), 0.0, 1.0)
    return Protocol(
        name=name,
        description=description,
        source=str(path),
        text_digest=digest,
        training=tuple(training),
        optimizer=optimizer,
        budget=budget,
        population=population,
        tuner_seeds=tuner_seeds,
        max_effort=max_effort,
        tests=tuple(tests),
        rank=rank,
        failure_error=failure_error,
        cvar_alpha=cvar_alpha,
    )
