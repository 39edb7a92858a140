"""``physfield benchmark``: the suite of worlds, every method, one leaderboard."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from physfield.cli.experiment import ExperimentBar
from physfield.cli.options import backend_for, out_option, with_cluster_options
from physfield.errors import ArgumentError
from physfield.genomes import GenomeSource, parse_source


def parse_genome(text: str) -> tuple[str, GenomeSource]:
    """``LABEL=RUN``: a label for the leaderboard, and a run directory, genome file or
    ``shipped:RECIPE``."""
    label, sep, source = text.partition("=")
    if not sep or not label.strip() or not source:
        raise ArgumentError(
            "genome", text, "must be LABEL=RUN (a run directory, a genome file or shipped:RECIPE)"
        )
    return label.strip(), parse_source(source, "genome")


@click.command("benchmark")
@click.option(
    "--worlds",
    "names",
    default=None,
    metavar="A,B",
    help="Only these worlds (comma-separated; default: the whole suite, docs/benchmark.md).",
)
@click.option(
    "--seeds",
    type=click.IntRange(2, 10_000),
    default=None,
    help="Held-out seeds per world and controller (default: each world's own, 30; 3 with --quick).",
)
@click.option(
    "--quick",
    is_flag=True,
    help="A first look: 3 seeds, episodes of a minute at most, the swarm left out.",
)
@click.option(
    "--genome",
    "genomes",
    multiple=True,
    metavar="LABEL=RUN",
    help="Also run this evolved field in every world, labelled LABEL: a run directory, a "
    "genome file or shipped:RECIPE (repeatable).",
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue OUT: skip the worlds whose results match the same files, controllers and seeds.",
)
@out_option(
    "runs/benchmark", "Folder for leaderboard.csv, leaderboard.md, report.html and worlds/."
)
@with_cluster_options
def command(
    names: str | None,
    seeds: int | None,
    quick: bool,
    genomes: tuple[str, ...],
    resume: bool,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Run the benchmark: every world of the suite (the square, failures, maps, floor
    plans, sensed maps, lossy radios, targets, patrol, traffic, real areas, the swarm),
    every controller that applies and the shipped evolved fields, on held-out seeds; write
    one leaderboard, ranked with intervals. Progress is shown per episode; each world's
    results are kept when it finishes, so Ctrl-C keeps what is done and --resume goes on."""
    from physfield.benchmark import Provenance, run_benchmark, select

    chosen = select(None if names is None else [n.strip() for n in names.split(",")], quick)
    fields = [parse_genome(g) for g in genomes]
    labels = [label for label, _ in fields]
    if len(set(labels)) < len(labels):
        raise ArgumentError("genome", ",".join(labels), "each label may appear once")
    provenance = Provenance.here("physfield " + shlex.join(sys.argv[1:]))
    with backend_for(scheduler, worker_wait) as backend, ExperimentBar() as bar:

        def progress(k: int, world: object, done: int, total: int) -> None:
            name = getattr(world, "name", "")
            bar.show(f"world {k + 1}/{len(chosen)} ({name}): {done}/{total} episodes")

        def finished(world: object, kept: bool, seconds: float) -> None:
            word = "kept from before" if kept else f"{seconds:.0f} s"
            bar.show(f"{getattr(world, 'name', '')}: done ({word})")
            if bar.on_terminal:
                click.echo(err=True)

        run_benchmark(
            chosen,
            out,
            provenance,
            seeds=seeds,
            quick=quick,
            genomes=fields,
            backend=backend,
            resume=resume,
            progress=progress,
            on_world=finished,
        )
    click.echo((out / "leaderboard.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (leaderboard.csv, leaderboard.md, report.html, worlds/)")
