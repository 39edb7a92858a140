"""Which figures apply to what: an episode file, or a run directory."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from physfield import plot
from physfield.config import Config
from physfield.episode import Episode, coverage_curves
from physfield.rundir import RunDir
from physfield.simulation import genome_size, simulate

__all__ = ["episode_figures", "is_run", "run_figures"]

COMPARISON_SEEDS = 10


def is_run(path: Path) -> bool:
    return path.is_dir() and RunDir.holds_run(path)


def episode_figures(
    ep: Episode,
    out: Path,
    stem: str = "episode",
    against: str | None = None,
    seed_label: str | None = None,
) -> list[Path]:
    """Heatmap, trajectories, field snapshots (of a controller with a field), and the
    response of its genome."""
    files = [
        plot.coverage_heatmap(ep, out / f"{stem}_heatmap", seed_label),
        plot.trajectories(ep, out / f"{stem}_trajectories"),
    ]
    if len(ep.field_weights):
        files.append(plot.field_snapshots(ep, out / f"{stem}_field"))
    if ep.genome is not None:
        path = out / f"{stem}_response"
        files.append(plot.weight_response(ep.config, ep.genome, path, against=against))
    return files


def coverage_comparison(cfg: Config, genome: np.ndarray, seeds: Sequence[int], out: Path) -> Path:
    """Coverage over time of a genome, random genomes and the static field, same seeds."""
    rng = np.random.default_rng(0)
    controllers = {
        "best genome": lambda seed: simulate(cfg, genome, seed),
        "random genome": lambda seed: simulate(cfg, rng.standard_normal(genome_size(cfg)), seed),
        "static field": lambda seed: simulate(cfg, None, seed),
    }
    curves = {}
    for label, run in controllers.items():
        episodes = [run(int(s)) for s in seeds]
        curves[label] = coverage_curves(episodes)
    return plot.coverage_over_time(curves, out, f"{len(seeds)} test seeds, mean and 95% CI")


def run_figures(
    runs: Sequence[Path],
    out: Path,
    generations: Sequence[int] = (),
    against: str | None = None,
) -> list[Path]:
    """The learning curve of all runs, and for the first: its best genome's response, one
    of its episodes, coverage over time against random genomes and the static field, and
    the response of the best genome of each of ``generations``."""
    from physfield.evolve import generation_best, test_seeds

    files = [plot.learning_curve(runs, out / "learning_curve")]
    run = runs[0]
    cfg = RunDir(run).config()
    for g in generations:
        genome, _ = generation_best(run, g)
        path = out / f"generation{g}_response"
        files.append(plot.weight_response(cfg, genome, path, against=against))
    if not (run / RunDir.BEST).exists():
        return files
    genome = RunDir(run).best_genome()
    seeds = test_seeds(cfg.evolution.seed, COMPARISON_SEEDS)
    first = f"the first of its test seeds ({plot.seed_text(int(seeds[0]))})"
    episode = simulate(cfg, genome, int(seeds[0]))
    files += episode_figures(episode, out, "best", against, first)
    files.append(coverage_comparison(cfg, genome, seeds, out / "coverage_over_time"))
    return files
