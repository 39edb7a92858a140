"""``physfield evolve``: evolve the field policy into a run directory."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from physfield.cli.options import (
    DEFAULTS,
    backend_for,
    load_config,
    with_cluster_options,
    with_config_options,
)
from physfield.cli.progress import EvolveProgress, run_interruptibly

E = DEFAULTS.evolution


@click.command("evolve")
@with_config_options
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=None,
    help="Run directory (default: runs/<timestamp>).",
)
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=None,
    help=f"Run seed: initial population, episode seeds, test seeds [evolution.seed, {E.seed}].",
)
@click.option(
    "--optimizer",
    type=click.Choice(["ga", "cma"]),
    default=None,
    help=f"The paper's GA or CMA-ES [evolution.optimizer, {E.optimizer}].",
)
@click.option(
    "--population",
    type=int,
    default=None,
    help=f"Individuals per generation [evolution.population, {E.population}].",
)
@click.option(
    "--generations",
    type=int,
    default=None,
    help=f"Generations [evolution.generations, {E.generations}].",
)
@click.option(
    "--episodes",
    type=int,
    default=None,
    help=f"Episodes per fitness evaluation [evolution.episodes_per_eval, {E.episodes_per_eval}].",
)
@click.option(
    "--test-seeds",
    type=int,
    default=None,
    help=f"Fresh seeds for the final best-vs-random comparison [evolution.test_seeds, "
    f"{E.test_seeds}].",
)
@click.option(
    "--resume",
    "resume_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Continue the run in this directory where it stopped (with its own config).",
)
@click.option("--quiet", is_flag=True, help="Print only the final summary.")
@with_cluster_options
def command(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    out: Path | None,
    seed: int | None,
    optimizer: str | None,
    population: int | None,
    generations: int | None,
    episodes: int | None,
    test_seeds: int | None,
    resume_dir: Path | None,
    quiet: bool,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Evolve the field policy and write a run directory.

    The run directory holds config.toml, history.csv, history.npz (every generation's best
    genome), best.npz, checkpoint.npz, .lock and, at the end, summary.json (the best genome
    against random genomes and the static field).
    """
    from physfield.evolve import FITNESS_UNITS, evolve

    knobs = {
        "evolution.seed": seed,
        "evolution.optimizer": optimizer,
        "evolution.population": population,
        "evolution.generations": generations,
        "evolution.episodes_per_eval": episodes,
        "evolution.test_seeds": test_seeds,
    }
    overrides = {k: v for k, v in knobs.items() if v is not None}
    if resume_dir is not None:
        if out is not None and out != resume_dir:
            raise click.UsageError("--resume names the run directory; drop --out")
        out = resume_dir
    elif out is None:
        out = Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    cfg = load_config(preset, config_file, sets, run=resume_dir)
    cfg = cfg.with_overrides(overrides) if overrides else cfg
    progress = EvolveProgress(cfg, quiet=quiet, on_terminal=sys.stdout.isatty())
    with backend_for(scheduler, worker_wait) as backend, progress:
        summary = run_interruptibly(
            lambda stop: evolve(
                cfg,
                out,
                resume=resume_dir is not None,
                on_generation=progress.generation,
                should_stop=stop,
                backend=backend,
                on_episodes=progress.episodes,
            )
        )
    b, r, s = summary["best"], summary["random_genomes"], summary["static_field"]
    unit = FITNESS_UNITS[cfg.evolution.fitness][1]
    click.echo(
        f"best genome {b['mean']:.1f} {unit} [{b['ci95'][0]:.1f}, {b['ci95'][1]:.1f}], "
        f"random genomes {r['mean']:.1f} [{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}], "
        f"static field {s['mean']:.1f} [{s['ci95'][0]:.1f}, {s['ci95'][1]:.1f}] "
        f"on {b['n']} test seeds ({100 * summary['best_over_random']:+.0f}% over random)"
    )
    click.echo(f"wrote {out}/ (config.toml, history.csv, history.npz, best.npz, summary.json)")
