"""``physfield compare``: several controllers on the same seeds."""

from __future__ import annotations

from pathlib import Path

import click

from physfield import streams
from physfield.cli.options import (
    backend_for,
    load_config,
    out_option,
    seed_option,
    with_cluster_options,
    with_config_options,
)
from physfield.config import Config
from physfield.genomes import shipped_for
from physfield.registry import applies, controllers


def default_controllers(cfg: Config, preset: str | None) -> str:
    """The preset's shipped field, when one ships, and every registered controller that
    runs without a genome and applies to the world (the target searchers only where there
    are targets, the planners on the known map only where it is known)."""
    kinds = [
        c.kind
        for c in controllers()
        if not c.needs_genome
        and applies(c, cfg.targets.count > 0, cfg.sensing.obstacles == "sensed")
    ]
    field = shipped_for(preset)
    return ",".join(([f"physfield:{field}"] if field else []) + kinds)


ALL_CONTROLLERS = ",".join(c.kind for c in controllers() if not c.needs_genome)
GENOME_KINDS = ", ".join(
    f"{c.kind}:FILE_OR_RUN (or {c.kind}:shipped:RECIPE)" for c in controllers() if c.needs_genome
)


@click.command("compare")
@with_config_options
@click.option(
    "--controllers",
    default=None,
    help=f"Comma-separated kinds; {GENOME_KINDS} runs a genome (e.g. runs/demo/best.npz). "
    f"Default: the preset's shipped field, where one ships, and {ALL_CONTROLLERS} (the "
    "target searchers only in a world with targets, the planners on a known map only where "
    "the map is known).",
)
@click.option(
    "--seeds",
    type=click.IntRange(1, 100_000),
    default=30,
    show_default=True,
    help="Episodes per controller, the same seeds for all.",
)
@seed_option("Where the episode seeds are drawn from.", default=0)
@out_option("runs/compare", "Folder for compare.csv, compare.md and the figure.")
@click.option(
    "--sensor-radius",
    "sensor_radius",
    type=click.FloatRange(min=0.0, max=1.0e3),
    default=1.0,
    show_default=True,
    help="Also score every controller with this coverage sensor radius, metres, beside the "
    "config's own (a second table; equal to it: one table).",
)
@with_cluster_options
def command(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    controllers: str | None,
    seeds: int,
    seed: int,
    out: Path,
    sensor_radius: float,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Run several controllers on the same seeds and compare coverage, time to 50% and
    90%, redundancy, contacts and distance flown (mean ± 95% CI).

    Each controller is scored twice: with the config's coverage sensor (the paper's: the
    cell under the agent) and with --sensor-radius, so that deployment methods, which
    stop once spread out, are seen fairly too."""
    from physfield.compare import compare_sensors, markdown_report, parse_controllers, write_results

    cfg = load_config(preset, config_file, sets)
    specs = parse_controllers(controllers or default_controllers(cfg, preset), cfg)
    episode_seeds = [int(s) for s in streams.seeds(seed, streams.COMPARE, seeds)]
    radii = list(dict.fromkeys([cfg.coverage.sensor_radius, sensor_radius]))
    with backend_for(scheduler, worker_wait) as backend:
        results = compare_sensors(cfg, specs, episode_seeds, radii, backend)
    files = write_results(results, out)
    click.echo(markdown_report(results), nl=False)
    click.echo(f"wrote {', '.join(str(f) for f in files)}")
