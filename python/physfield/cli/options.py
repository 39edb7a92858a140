"""What the verbs share: the config options and the one rule for reading a config, the
cluster options and the backend they open, genomes, and the one check for an extra."""

from __future__ import annotations

import importlib.util
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click
import numpy as np

from physfield.backend import Backend, LocalBackend
from physfield.config import Config, presets
from physfield.errors import ArgumentError, MissingExtra
from physfield.genomes import (
    GenomeSource,
    Shipped,
    genome_of,
    own_config,
    parse_source,
    shipped_for,
)

__all__ = [
    "DEFAULTS",
    "GenomeSourceType",
    "backend_for",
    "flown_genome",
    "genome_option",
    "load_config",
    "out_option",
    "require_extra",
    "seed_option",
    "with_cluster_options",
    "with_config_options",
]

#: The built-in defaults, for help texts (the config owns them, not the CLI).
DEFAULTS = Config()

#: The module each extra provides, to check it is installed.
EXTRA_MODULES = {
    "plot": "matplotlib",
    "torch": "torch",
    "distributed": "distributed",
    "rl": "gymnasium",
    "ros": "zenoh",
    "viz": "foxglove",
    "mavlink": "pymavlink",
}


def has_extra(extra: str) -> bool:
    """Whether the optional ``extra`` is installed (its module can be found)."""
    return importlib.util.find_spec(EXTRA_MODULES[extra]) is not None


def require_extra(extra: str, feature: str) -> None:
    """Raises ``MissingExtra`` (one line naming the pip command) unless ``extra`` is
    installed."""
    if not has_extra(extra):
        raise MissingExtra(extra, feature)


def parse_sets(values: tuple[str, ...]) -> dict[str, object]:
    """``--set section.key=value`` items as overrides; values read as TOML, else text."""
    overrides: dict[str, object] = {}
    for item in values:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise click.BadParameter(f"{item!r}: expected section.key=value", param_hint="--set")
        try:
            overrides[key.strip()] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            overrides[key.strip()] = raw
    return overrides


def load_config(
    preset: str | None,
    config: Path | None,
    sets: tuple[str, ...],
    run: Path | None = None,
) -> Config:
    """The one rule for a verb's config: ``--preset`` or ``--config`` when given; else the
    config of the run directory ``run`` (a run brings its own config), when there is one;
    else the ``paper`` preset. Each ``--set`` is then applied to it."""
    if preset and config:
        raise click.UsageError("give --preset or --config, not both")
    own = own_config(run) if run is not None and not preset and not config else None
    if config:
        cfg = Config.from_toml(config)
    elif own is not None:
        cfg = own
    else:
        cfg = Config.preset(preset or "paper")
    return cfg.with_overrides(parse_sets(sets)) if sets else cfg


def flown_genome(
    cfg: Config, preset: str | None, genome: GenomeSource | None
) -> tuple[Config, np.ndarray | None, str]:
    """What a verb flies: the genome named, or, for the evolved field with none named, the
    shipped field of ``preset`` where one ships (else the static field); a shipped genome
    on its own network. The config to fly it on, its genes, and what it is, in words."""
    if genome is None and cfg.controller.kind == "physfield":
        genome = shipped_for(preset)
    if genome is None:
        return cfg, None, "static field" if cfg.controller.kind == "physfield" else "no genome"
    if isinstance(genome, Shipped):
        return cfg.with_overrides(genome.network()), genome_of(genome), str(genome)
    return cfg, genome_of(genome), "genome"


def stacked(options: list[Callable[[Any], Any]]) -> Callable[[Any], Any]:
    """One decorator applying ``options`` in order (the first shows first in --help)."""

    def apply(f: Any) -> Any:
        for option in reversed(options):
            f = option(f)
        return f

    return apply


with_config_options = stacked(
    [
        click.option(
            "--preset",
            type=click.Choice(presets()),
            default=None,
            help="Built-in config (default: a run directory's own, else paper).",
        ),
        click.option(
            "--config",
            "config_file",
            type=click.Path(exists=True, dir_okay=False, path_type=Path),
            help="TOML config file instead of a preset.",
        ),
        click.option(
            "--set",
            "sets",
            multiple=True,
            metavar="SECTION.KEY=VALUE",
            help="Override one config value, e.g. --set agents.count=8 (repeatable).",
        ),
    ]
)

with_cluster_options = stacked(
    [
        click.option(
            "--scheduler",
            default=None,
            metavar="tcp://HOST:PORT",
            help="Run the episodes on this Dask scheduler's workers (pip install "
            "'physfield[distributed]'); the results are the same as here.",
        ),
        click.option(
            "--worker-wait",
            "worker_wait",
            type=click.FloatRange(min=0.1, max=86_400.0),
            default=60.0,
            show_default=True,
            help="Seconds to wait for a Dask worker (or a lost scheduler) before stopping.",
        ),
    ]
)


def live_port_option() -> Callable[[Any], Any]:
    """``--live-port``: the Foxglove WebSocket's port for ``--live``."""
    return click.option(
        "--live-port",
        type=click.IntRange(0, 65535),
        default=8765,
        show_default=True,
        help="The WebSocket's port for --live (0: any free one).",
    )


def out_option(default: str | None, what: str, *, file: bool = False) -> Callable[[Any], Any]:
    """``--out``: a folder (or, with ``file``, a file) the verb writes; required when there is
    no ``default``."""
    return click.option(
        "--out",
        type=click.Path(file_okay=file, dir_okay=not file, path_type=Path),
        default=None if default is None else Path(default),
        required=default is None and file,
        show_default=default is not None,
        help=what,
    )


class GenomeSourceType(click.ParamType):
    """A genome file, a run directory (which brings its own config) or ``shipped:RECIPE``
    (a genome shipped with the package, which brings its recipe's)."""

    name = "FILE|RUN|shipped:RECIPE"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, Path | Shipped):
            return value
        try:
            return parse_source(str(value))
        except ArgumentError as err:
            self.fail(f"{err.value}: {err.problem}", param, ctx)


def genome_option(what: str, *, required: bool = True) -> Callable[[Any], Any]:
    """``--genome``: a genome file, a run directory or ``shipped:RECIPE``."""
    return click.option("--genome", type=GenomeSourceType(), required=required, help=what)


def seed_option(what: str, default: int | None, maximum: int = 2**63 - 1) -> Callable[[Any], Any]:
    """``--seed``: an episode or run seed."""
    return click.option(
        "--seed",
        type=click.IntRange(0, maximum),
        default=default,
        show_default=default is not None,
        help=what,
    )


@contextmanager
def backend_for(scheduler: str | None, worker_wait: float) -> Iterator[Backend]:
    """This machine's cores, or the Dask cluster at ``scheduler``, closed afterwards."""
    if scheduler is None:
        backend: Backend = LocalBackend()
    else:
        require_extra("distributed", "--scheduler")
        from physfield.distributed import DaskBackend

        backend = DaskBackend(scheduler, worker_wait=worker_wait)
    try:
        yield backend
    finally:
        backend.close()
