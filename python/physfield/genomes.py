"""Genomes by where they come from: a file or run directory, or one shipped with the
package (``shipped:RECIPE``, docs/benchmark.md#shipped-fields).

A shipped genome is the best genome of ``physfield evolve --preset RECIPE`` (the preset's
own seed and budget), stored in ``genomes/RECIPE.json`` with the network it runs (its
recipe's ``[policy]`` section). Runs are deterministic, so the recipe reproduces it bit for
bit (a test re-evolves the cheapest; ``make genomes`` re-evolves them all). ``genomes/
index.toml`` lists the shipped recipes and the presets whose field each is by default.
"""

from __future__ import annotations

import functools
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from physfield.config import Config, presets
from physfield.errors import ArgumentError
from physfield.files import FileFormatError, read_genome
from physfield.rundir import RunDir

__all__ = [
    "SHIPPED_FORMAT",
    "GenomeSource",
    "Shipped",
    "genome_of",
    "network_of",
    "own_config",
    "parse_source",
    "reading_of",
    "shipped",
    "shipped_for",
    "shipped_recipes",
    "shipped_record",
]

SHIPPED_FORMAT = "physfield-shipped-genome/1"
PREFIX = "shipped:"
#: How a genome's field is read (docs/model.md#how-agents-read-the-field): keys a genome
#: brings with it, beside its network, since it was evolved to be read that way.
READING = (
    "field.combine",
    "field.sharpness",
    "field.speed",
    "field.endgame",
    "field.endgame_weight",
    "agents.noise",
)


@dataclass(frozen=True, eq=False)
class Shipped:
    """A genome shipped with the package: the best of ``physfield evolve --preset
    recipe``."""

    recipe: str
    genome: np.ndarray
    #: Its recipe's ``[policy]`` section: the network the genes are the weights of.
    policy: dict[str, Any]
    #: How its recipe reads the field (``READING``'s keys).
    reading: dict[str, Any]
    #: Its fitness on its last generation's seeds, as ``best.npz`` holds it.
    fitness: float
    generation: int
    #: The presets whose field it is when no genome is named.
    serves: tuple[str, ...]

    def __str__(self) -> str:
        return f"{PREFIX}{self.recipe}"

    def config(self) -> Config:
        """Its recipe's config, on the network it was evolved with."""
        return Config.preset(self.recipe).with_overrides(self.network())

    def network(self) -> dict[str, Any]:
        """Its ``[policy]`` section and how its field is read, as overrides."""
        return {**{f"policy.{k}": v for k, v in self.policy.items()}, **self.reading}


#: Where a genome comes from: a file (``.npy``, ``.npz``, ``policy.json``) or a run
#: directory, or a shipped genome.
GenomeSource = Path | Shipped


def _folder() -> Any:
    return resources.files("physfield").joinpath("genomes")


@functools.cache
def _index() -> dict[str, tuple[str, ...]]:
    """Recipe → the presets it serves, from ``genomes/index.toml``."""
    data = tomllib.loads(_folder().joinpath("index.toml").read_text())
    return {recipe: tuple(entry.get("serves", [recipe])) for recipe, entry in data.items()}


def shipped_recipes() -> tuple[str, ...]:
    """The recipes whose genomes ship with the package, in the index's order."""
    return tuple(_index())


@functools.cache
def shipped(recipe: str) -> Shipped:
    """The shipped genome of ``recipe``; an ``ArgumentError`` naming the shipped ones when
    none ships."""
    if recipe not in _index():
        raise ArgumentError(
            "genome",
            f"{PREFIX}{recipe}",
            f"no genome ships for that recipe; shipped: {', '.join(shipped_recipes())}",
        )
    file = _folder().joinpath(f"{recipe}.json")
    what = f"shipped genome {recipe}.json"
    try:
        data = json.loads(file.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise FileFormatError(f"{what}: cannot be read ({err})") from None
    genes = data.get("genome") if isinstance(data, dict) else None
    if data.get("format") != SHIPPED_FORMAT or not isinstance(genes, list):
        raise FileFormatError(f"{what}: is not a {SHIPPED_FORMAT} file")
    if not all(isinstance(g, float) and math.isfinite(g) for g in genes):
        raise FileFormatError(f"{what}: 'genome' must be a list of finite numbers")
    return Shipped(
        recipe=recipe,
        genome=np.array(genes, dtype=np.float64),
        policy=dict(data["policy"]),
        reading=dict(data.get("reading", {})),
        fitness=float(data["fitness"]),
        generation=int(data["generation"]),
        serves=_index()[recipe],
    )


def shipped_for(preset: str | None) -> Shipped | None:
    """The shipped genome whose recipe serves ``preset`` (the field that preset flies when
    no genome is named), or None."""
    for recipe, serves in _index().items():
        if preset is not None and preset in serves:
            return shipped(recipe)
    return None


def parse_source(text: str, option: str = "genome") -> GenomeSource:
    """``shipped:RECIPE`` (checked against what ships) or a path, which must exist; an
    ``ArgumentError`` naming ``option`` otherwise."""
    if text.startswith(PREFIX):
        try:
            return shipped(text.removeprefix(PREFIX))
        except ArgumentError as err:
            raise ArgumentError(option, err.value, err.problem) from None
    path = Path(text)
    if not path.exists():
        raise ArgumentError(
            option, text, "does not exist (a file, a run directory or shipped:RECIPE)"
        )
    return path


def genome_of(source: GenomeSource) -> np.ndarray:
    """The genes of ``source``."""
    return source.genome.copy() if isinstance(source, Shipped) else read_genome(source)


def own_config(source: GenomeSource) -> Config | None:
    """The config a genome brings: a shipped one's recipe, a run directory's own; None for a
    bare file."""
    if isinstance(source, Shipped):
        return source.config()
    run = RunDir(source)
    return run.config() if run.has_config else None


def reading_of(cfg: Config) -> dict[str, Any]:
    """How ``cfg`` reads its field (``READING``'s keys), as overrides."""
    data = cfg.model_dump(mode="json")
    return {key: data[key.split(".")[0]][key.split(".")[1]] for key in READING}


def network_of(source: GenomeSource, cfg: Config | None = None) -> dict[str, Any]:
    """The config keys a genome's field runs with, as overrides: the ``[policy]`` section
    it was evolved with and how it read the field (its own config's, else ``cfg``'s; none
    for a bare file and no ``cfg``)."""
    if isinstance(source, Shipped):
        return source.network()
    own = own_config(source) or cfg
    if own is None:
        return {}
    policy = {f"policy.{k}": v for k, v in own.policy.model_dump(mode="json").items()}
    return {**policy, **reading_of(own)}


def shipped_record(recipe: str, run: Path) -> dict[str, Any]:
    """What ``genomes/RECIPE.json`` holds for the run directory ``run`` of ``physfield evolve
    --preset recipe``: its best genome and its recipe's network."""
    if recipe not in presets():
        raise ArgumentError("recipe", recipe, f"is not a preset {presets()}")
    cfg = Config.preset(recipe)
    if RunDir(run).config() != cfg:
        raise ArgumentError("run", str(run), f"was not evolved with the {recipe} preset")
    best = np.load(run / RunDir.BEST, allow_pickle=False)
    return {
        "format": SHIPPED_FORMAT,
        "recipe": recipe,
        "command": f"physfield evolve --preset {recipe}",
        "genome": [float(g) for g in best["genome"]],
        "fitness": float(best["fitness"]),
        "generation": int(best["generation"]),
        "policy": cfg.policy.model_dump(mode="json"),
        "reading": reading_of(cfg),
    }
