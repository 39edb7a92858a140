"""``physfield experiment``: the shapes, failures, maps, rooms, comms, targets, endurance and
unknown-maps experiments."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from physfield.cli.options import (
    backend_for,
    genome_option,
    load_config,
    out_option,
    require_extra,
    with_cluster_options,
    with_config_options,
)
from physfield.genomes import GenomeSource, genome_of, own_config

if TYPE_CHECKING:
    from physfield.compare import ControllerSpec
    from physfield.config import Config


@click.group("experiment")
def group() -> None:
    """Experiments of the paper, reproduced, and of what lies beyond it."""


def seeds_option(what: str, default: int = 30) -> Callable[[Any], Any]:
    return click.option(
        "--seeds", type=click.IntRange(2, 10_000), default=default, show_default=True, help=what
    )


def field_with_own_network(label: str, source: Path, cfg: Config) -> ControllerSpec:
    """The field of the genome at ``source`` with its run's own network (``field_spec``)."""
    from physfield.compare import field_spec

    return field_spec(label, source, cfg)


GENOME_HELP = (
    "a run directory (whose config is used unless --preset or --config is given), best.npz, "
    ".npy, policy.json, or shipped:RECIPE (a genome shipped with PhysField)."
)


@group.command("shapes")
@with_config_options
@seeds_option("Episodes per shape, the same seeds for every shape.")
@out_option("runs/shapes", "Folder for the results.")
@with_cluster_options
def shapes(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Weight-vs-distance response shapes (Section VI): fit each into a genome, run each on
    the same seeds, and write shapes.csv, shapes.md and a figure. Needs torch and matplotlib."""
    require_extra("plot", "the shapes experiment")
    require_extra("torch", "the shapes experiment")
    from physfield.experiments.shapes import run_shapes

    cfg = load_config(preset, config_file, sets)
    with backend_for(scheduler, worker_wait) as backend:
        run_shapes(cfg, seeds, out, backend=backend)
    click.echo((out / "shapes.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (shapes.csv, shapes.md, shapes.png, shapes.svg)")


@group.command("failures")
@with_config_options
@genome_option(f"The evolved field: {GENOME_HELP}")
@seeds_option("Episodes per controller and condition, the same seeds for all.")
@out_option("runs/failures", "Folder for failures.csv, failures.md and the figure.")
@with_cluster_options
def failures(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller (the genome's field, coverage-field, the walks, PherPhys, StiCo,
    repulsive, static field, lawnmower with and without replanning) on the same seeds,
    without and with agents failing mid-run (the config's failures, or 2 agents in
    [20, 60] s). Writes failures.csv, failures.md and coverage over time."""
    from physfield.experiments.failures import run_failures

    cfg = load_config(preset, config_file, sets, run=genome)
    genes = genome_of(genome)
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        run_failures(cfg, genes, seeds, out, backend=backend, progress=bar.progress)
    click.echo((out / "failures.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (failures.csv, failures.md, failures_coverage.png, report.html)")


@group.command("maps")
@with_config_options
@genome_option(
    f"The field evolved on maps (a run's training maps give the generalization gap): {GENOME_HELP}"
)
@click.option(
    "--without-maps",
    type=click.Path(exists=True, path_type=Path),
    help="A genome evolved without maps, run beside it: a run directory (say of "
    "coverage-30s; its network's inputs are used) or a genome file for this config's network.",
)
@seeds_option("Held-out maps per controller and condition, the same maps for all.")
@out_option("runs/maps", "Folder for maps.csv, maps.md and the gallery.")
@with_cluster_options
def maps(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource,
    without_maps: Path | None,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller (the genome's field, coverage-field, the correlated walk, PherPhys,
    StiCo, the lawnmower with and without replanning) on the same held-out random maps,
    sparse and dense, without and with agents failing. Writes maps.csv, maps.md (with the
    field's generalization gap) and a gallery of six test maps."""
    from physfield.experiments.maps import run_maps, training_seeds

    cfg = load_config(preset, config_file, sets, run=genome)
    if cfg.area.random_obstacles is None:
        raise click.ClickException(
            "the maps experiment needs random maps: use --preset maps, or set area.random_obstacles"
        )
    # A run's training maps give the generalization gap (a shipped genome's: its recipe's).
    own = own_config(genome)
    train = training_seeds(own, seeds) if own is not None else None
    others = None
    if without_maps:
        others = [field_with_own_network("evolved without maps", without_maps, cfg)]
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        genes = genome_of(genome)
        run_maps(
            cfg,
            genes,
            seeds,
            out,
            backend=backend,
            train=train,
            others=others,
            progress=bar.progress,
        )
    click.echo((out / "maps.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (maps.csv, maps.md, maps_gallery.png, report.html)")


@group.command("rooms")
@with_config_options
@genome_option(f"The field evolved on floor plans (say of rooms-30s): {GENOME_HELP}")
@click.option(
    "--office/--no-office",
    default=True,
    show_default=True,
    help="Run every controller on the shipped office too (the same world on its map).",
)
@seeds_option("Held-out plans per controller and condition, the same plans for all.")
@out_option("runs/rooms", "Folder for rooms.csv, rooms.md, the figure and the gallery.")
@with_cluster_options
def rooms(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource,
    office: bool,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller (the genome's field, coverage-field with path and with straight
    distance, frontier, PherPhys, StiCo, the correlated walk, the lawnmower with and without
    replanning) on the same held-out floor plans and on the office, without and with agents
    failing. Writes rooms.csv, rooms.md (with the field's comparisons), rooms.png and a
    gallery of six test plans with the evolved team's paths."""
    from physfield.experiments.rooms import run_rooms

    cfg = load_config(preset, config_file, sets, run=genome)
    if cfg.area.random_rooms is None:
        raise click.ClickException(
            "the rooms experiment needs floor plans: use --preset rooms, or set area.random_rooms"
        )
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        genes = genome_of(genome)
        run_rooms(cfg, genes, seeds, out, backend=backend, office=office, progress=bar.progress)
    click.echo((out / "rooms.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (rooms.csv, rooms.md, rooms.png, rooms_gallery.png, report.html)")


@group.command("comms")
@with_config_options
@genome_option(
    f"The field evolved with local comms (its config, with local comms, is used): {GENOME_HELP}"
)
@click.option(
    "--global-genome",
    type=click.Path(exists=True, path_type=Path),
    help="A field evolved with global comms, run beside it: a run directory (say of "
    "coverage-30s; its network's inputs are used) or a genome file for this config's network.",
)
@seeds_option("Held-out seeds per controller, setting and condition, the same for all.")
@out_option("runs/comms", "Folder for comms.csv, comms.md and the figure.")
@with_cluster_options
def comms(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource,
    global_genome: GenomeSource | None,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Coverage against radio range (1, 2, 5, 10, 20 m and global) and message loss (0,
    0.3, 0.7, and the config's own), without and with agents failing: the evolved fields,
    PherPhys, StiCo, the correlated walk and the lawnmower with and without replanning, on
    the same held-out seeds. Writes comms.csv, comms.md and comms.png."""
    from physfield.compare import ControllerSpec
    from physfield.experiments.comms import run_comms

    cfg = load_config(preset, config_file, sets, run=genome)
    fields = [ControllerSpec("field (trained local)", "physfield", genome_of(genome))]
    if global_genome:
        fields.append(field_with_own_network("field (trained global)", global_genome, cfg))
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        run_comms(cfg, fields, seeds, out, backend=backend, progress=bar.progress)
    click.echo((out / "comms.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (comms.csv, comms.md, comms.png, comms.svg, report.html)")


@group.command("targets")
@with_config_options
@genome_option(
    f"The field evolved for targets (say of targets-30s; its run's network is used; the world "
    f"is the targets preset unless --preset or --config is given): {GENOME_HELP}"
)
@seeds_option("Held-out seeds per controller and condition, the same for all.")
@out_option("runs/targets-experiment", "Folder for targets.csv, targets.md and the figures.")
@with_cluster_options
def targets(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller searching for the same moving targets on held-out seeds, drifting
    and evasive: the evolved field, the probability field, greedy search, the lawnmower
    (once and repeating), frontier, the coverage field, the correlated walk, PherPhys and
    StiCo. Writes targets.csv, targets.md (mean time to detection, to the last and the
    first, the fraction found) and figures of targets found and idleness over time."""
    from physfield.experiments.targets import run_targets

    cfg = load_config(preset or (None if config_file else "targets"), config_file, sets)
    if cfg.targets.count == 0:
        raise click.UsageError("the targets experiment needs targets: use --preset targets")
    field = field_with_own_network("evolved field", genome, cfg)
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        run_targets(
            cfg, field.genome, seeds, out, backend=backend, progress=bar.progress, field=field
        )
    click.echo((out / "targets.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (targets.csv, targets.md, targets_found_*.png, report.html)")


@group.command("endurance")
@with_config_options
@genome_option(
    f"The field to fly (its run's network is used; the world is the sar preset unless "
    f"--preset or --config is given): {GENOME_HELP}",
    required=False,
)
@seeds_option(
    "Held-out seeds per controller and condition, the same for all (90-minute missions).",
    default=10,
)
@out_option("runs/endurance", "Folder for the tables, the figures and report.html.")
@with_cluster_options
def endurance(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource | None,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller on a 90-minute search with batteries, fixed wings then multirotors:
    the evolved field (the search area's shipped field unless --genome is given), the
    coverage field, the lawnmower, frontier, greedy search, the probability field and the
    correlated walk. Writes results.md (coverage, t90, the mean time to detection, sorties,
    the transit share and agents run dry) and figures of coverage and agents in the air
    over time."""
    from physfield.experiments.endurance import run_endurance
    from physfield.genomes import parse_source

    cfg = load_config(preset or (None if config_file else "sar"), config_file, sets)
    if not cfg.energy.capacity > 0:
        raise click.UsageError("the endurance experiment needs batteries: use --preset sar")
    source = genome or parse_source("shipped:traffic-sharp", "genome")
    field = field_with_own_network("evolved field", source, cfg)
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        run_endurance(cfg, field, seeds, out, backend=backend, progress=bar.progress)
    click.echo((out / "results.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (results.md, endurance_*.png, report.html)")


@group.command("unknown")
@with_config_options
@genome_option(
    f"The field evolved on sensed maps (say of unknown-maps-30s; its run's network is used; "
    f"the world is the unknown-maps preset unless --preset or --config is given): {GENOME_HELP}"
)
@seeds_option("Held-out maps per controller and condition, the same for all.")
@out_option("runs/unknown", "Folder for unknown.csv, unknown.md and the figure.")
@with_cluster_options
def unknown(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller on the same held-out maps, known in advance and sensed in flight,
    without and with failures: the evolved field, the coverage field, frontier, the
    lawnmower with and without replanning, the correlated walk, PherPhys and StiCo. Writes
    unknown.csv, unknown.md (coverage, t90, contacts per agent-minute, the known fraction
    and replans, known against sensed) and unknown.png (the coverage each loses when the
    map becomes unknown). --preset unknown-rooms runs it on floor plans."""
    from physfield.experiments.unknown import has_obstacles, run_unknown

    cfg = load_config(preset or (None if config_file else "unknown-maps"), config_file, sets)
    if not has_obstacles(cfg):
        raise click.UsageError(
            "the unknown experiment needs obstacles: use --preset unknown-maps or unknown-rooms"
        )
    field = field_with_own_network("evolved field", genome, cfg)
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:
        run_unknown(cfg, field, seeds, out, backend=backend, progress=bar.progress)
    click.echo((out / "unknown.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (unknown.csv, unknown.md, unknown.png, report.html)")


class ExperimentBar:
    """Progress per episode: one line rewritten in place on a terminal, a line each
    elsewhere (a log file, CI)."""

    def __init__(self) -> None:
        self.on_terminal = sys.stderr.isatty()

    def __enter__(self) -> ExperimentBar:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.on_terminal:
            click.echo(err=True)

    def progress(self, k: int, name: str, done: int, total: int) -> None:
        """An experiment's progress (``ExperimentProgress``) as a line."""
        self.show(f"condition {k + 1} ({name}): {done}/{total} episodes")

    def show(self, line: str) -> None:
        if self.on_terminal:
            click.echo(f"\r{line}\x1b[K", err=True, nl=False)
        else:
            click.echo(line, err=True)


@group.command("run")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@out_option(None, "Folder for results.csv, episodes.csv, results.md and results.png.")
@with_cluster_options
def run_file(file: Path, out: Path | None, scheduler: str | None, worker_wait: float) -> None:
    """An experiment file: a base (preset or config file), conditions and/or a sweep,
    controllers, seeds and measures (docs: Experiments). Every condition × controller runs
    on the same held-out seeds, progress shown per episode; the files are rewritten after
    each condition, so Ctrl-C keeps the conditions done. OUT defaults to runs/FILE's
    name."""
    from physfield.experiments.runner import load_experiment, run_experiment

    exp = load_experiment(file)
    out = out or Path("runs") / file.stem
    conditions = len(exp.conditions)
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:

        def progress(k: int, name: str, done: int, total: int) -> None:
            bar.show(f"condition {k + 1}/{conditions} ({name}): {done}/{total} episodes")

        run_experiment(exp, out, backend, progress)
    click.echo((out / "results.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (results.csv, episodes.csv, results.md, results.png, report.html)")
