"""The benchmark's worlds (docs/benchmark.md): one experiment file each, in
``benchmark/worlds/``, run by the experiment runner, with a ``[benchmark]`` table the
runner leaves alone: the world's title, its place in the suite, the measure it ranks by
(the file's first measure; ``then`` breaks its ties), the episode length of ``--quick``,
and whether only the full suite runs it."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from typing import Any

import tomli_w

from physfield.compare import ControllerSpec, field_spec
from physfield.errors import ArgumentError
from physfield.experiments.runner import Experiment, load_experiment
from physfield.genomes import GenomeSource

__all__ = [
    "QUICK_SEEDS",
    "World",
    "higher_is_better",
    "load_world",
    "named",
    "select",
    "worlds",
]

#: Seeds per world with ``--quick``.
QUICK_SEEDS = 3
#: The measures where more is better; every other (times, idleness, contacts) is less.
HIGHER = frozenset({"coverage_m2", "coverage_fraction", "found_fraction", "known_fraction"})


#: How a table names the measures.
NAMES = {
    "coverage_fraction": "coverage",
    "time_to_99": "time to 99%",
    "time_to_90": "time to 90%",
    "time_to_50": "time to 50%",
    "time_to_all": "time to find all",
    "found_fraction": "fraction found",
    "idleness_worst": "worst idleness",
    "idleness_mean": "mean idleness",
    "detection_mean": "mean time to detection",
}


def named(measure: str) -> str:
    """A measure as a table names it."""
    return NAMES.get(measure, measure.replace("_", " "))


def higher_is_better(measure: str) -> bool:
    """Whether a larger ``measure`` ranks first."""
    return measure in HIGHER


@dataclass(frozen=True)
class World:
    """One world of the suite, as its file declares it."""

    name: str
    title: str
    text: str
    #: What it ranks by (the file's first measure), and what is shown beside it.
    measure: str
    beside: tuple[str, ...]
    #: The measure that breaks ties on ``measure``, if any.
    then: str | None
    quick_duration: float
    full_only: bool

    def describe(self) -> str:
        """The measure in words, with its direction."""
        direction = "more" if higher_is_better(self.measure) else "less"
        text = f"{named(self.measure)} ({direction} is better)"
        return text + (f", then {named(self.then)}" if self.then else "")


def _folder() -> Any:
    return resources.files("physfield").joinpath("benchmark", "worlds")


def _world(name: str, text: str) -> World:
    data = tomllib.loads(text)
    meta = data.get("benchmark", {})
    measures = data["measures"]
    then = meta.get("then")
    if then is not None and then not in measures:
        raise ValueError(f"benchmark world {name}: then = {then!r} is not one of its measures")
    return World(
        name=name,
        title=meta.get("title", name),
        text=text,
        measure=measures[0],
        beside=tuple(m for m in measures[1:]),
        then=then,
        quick_duration=float(meta.get("quick_duration", 60.0)),
        full_only=bool(meta.get("full_only", False)),
    )


def worlds() -> list[World]:
    """Every world of the suite, in its order."""
    found = []
    for file in _folder().iterdir():
        if file.name.endswith(".toml"):
            text = file.read_text()
            order = tomllib.loads(text).get("benchmark", {}).get("order", math.inf)
            found.append((order, file.name.removesuffix(".toml"), text))
    return [_world(name, text) for _, name, text in sorted(found)]


def select(names: list[str] | None, quick: bool) -> list[World]:
    """The worlds named (every one of the suite when None; with ``quick``, those not kept
    for the full suite); an ``ArgumentError`` naming ``--worlds`` for an unknown name."""
    suite = worlds()
    if names is None:
        return [w for w in suite if not (quick and w.full_only)]
    by_name = {w.name: w for w in suite}
    unknown = [n for n in names if n not in by_name]
    if unknown or not names:
        raise ArgumentError(
            "worlds", ",".join(unknown) or "''", f"choose from {', '.join(by_name)}"
        )
    return [by_name[n] for n in dict.fromkeys(names)]


def load_world(
    world: World,
    seeds: int | None,
    quick: bool,
    genomes: list[tuple[str, GenomeSource]],
) -> Experiment:
    """The experiment of ``world``: its own seeds (``seeds`` of them when given, 3 with
    ``quick``, whose episodes are cut to the world's quick length), the genomes given first
    (each on its own network), then the file's controllers."""
    text = world.text
    if quick:
        data = tomllib.loads(text)
        data["duration"] = min(float(data.get("duration", math.inf)), world.quick_duration)
        text = tomli_w.dumps(data)
    count = QUICK_SEEDS if quick and seeds is None else seeds
    extra: list[ControllerSpec] = [field_spec(label, src, None) for label, src in genomes]
    exp = load_experiment(f"{world.name}.toml", None, extra, count, None, text)
    command = f"physfield benchmark --worlds {world.name}"
    return dataclasses.replace(exp, command=command)
