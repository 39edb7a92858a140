"""The evolution loop (the paper's GA, or CMA-ES) writing a run directory (``RunDir``).

Every file is written atomically, the checkpoint last, and ``history.csv`` and
``best.npz`` are rebuilt from the checkpoint on resume (``run_state``), so a run killed at
any moment (even ``kill -9``) resumes to exactly the files of an uninterrupted run,
wall-clock columns aside.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from physfield import streams
from physfield.backend import Backend, LocalBackend
from physfield.config import Config
from physfield.episode import atomic_write
from physfield.errors import ClusterError, Interrupted, RunError
from physfield.files import FileFormatError, read_npz
from physfield.fitness import generation_fitness, reselect_fitness, stage_seconds
from physfield.optimizers import CMAES, GeneticAlgorithm, Optimizer
from physfield.run_state import GenerationRecord, prepare_run, restore_state, write_run_files
from physfield.rundir import RunDir
from physfield.simulation import genome_size
from physfield.stats import describe

__all__ = [
    "GenerationRecord",
    "Interrupted",
    "RunError",
    "evolve",
    "generation_best",
    "generation_seeds",
    "make_optimizer",
    "test_seeds",
]

CONFIG, HISTORY_GENOMES, CHECKPOINT, SUMMARY = (
    RunDir.CONFIG,
    RunDir.HISTORY_GENOMES,
    RunDir.CHECKPOINT,
    RunDir.SUMMARY,
)


def generation_seeds(run_seed: int, generation: int, count: int) -> np.ndarray:
    """The episode seeds every individual of one generation is evaluated on."""
    return streams.seeds(run_seed, streams.GENERATION, count, generation)


def test_seeds(run_seed: int, count: int) -> np.ndarray:
    """Fresh seeds for the final comparison, disjoint in stream from every training seed."""
    return streams.seeds(run_seed, streams.TEST, count)


def make_optimizer(cfg: Config) -> Optimizer:
    """The optimizer the ``[evolution]`` section asks for."""
    e = cfg.evolution
    d = genome_size(cfg)
    if e.optimizer == "cma":
        return CMAES(
            d, e.population, e.cma_sigma, e.seed, e.restarts, e.restart_regime, e.restart_patience
        )
    return GeneticAlgorithm(
        d, e.population, e.selectivity, e.mutation_rate, e.mutation_sigma, e.seed
    )


def generation_best(run: str | Path, generation: int) -> tuple[np.ndarray, float]:
    """The best genome of one generation of a run, and its fitness (from history.npz)."""
    path = Path(run) / HISTORY_GENOMES
    h = read_npz(path, "history", ["genomes", "fitness"], {"genomes": "f", "fitness": "f"})
    genomes, fitness = h["genomes"], h["fitness"]
    if genomes.ndim != 2 or len(fitness) != len(genomes):
        raise FileFormatError(f"history {path}: genomes and fitness disagree in shape")
    if not 0 <= generation < len(genomes):
        raise RunError(
            "generation",
            generation,
            f"{path} holds generations 0 to {len(genomes) - 1}",
            path=Path(run),
        )
    return np.asarray(genomes[generation], dtype=np.float64), float(fitness[generation])


def _summary(cfg: Config, best_genome: np.ndarray, backend: Backend) -> dict[str, Any]:
    e = cfg.evolution
    seeds = test_seeds(e.seed, e.test_seeds)
    rng = streams.rng(e.seed, streams.RANDOM_GENOMES)
    randoms = rng.standard_normal((e.test_seeds, genome_size(cfg)))
    best = backend.evaluate(cfg, best_genome[None, :], seeds)[0]
    random_scores = backend.evaluate(cfg, randoms, seeds)
    static = backend.evaluate(cfg, None, seeds)[0]
    # Random genomes: the interval is over the per-genome means, the std over all episodes.
    random_stats = describe(random_scores.mean(axis=1))
    random_stats["std"] = float(random_scores.std(ddof=1))
    best_stats, static_stats = describe(best), describe(static)
    return {
        "test_seeds": [int(s) for s in seeds],
        "episode_seconds": cfg.episode.duration,
        "best": best_stats,
        "random_genomes": random_stats,
        "static_field": static_stats,
        "fitness": cfg.evolution.fitness,
        "best_over_random": _gain(best_stats["mean"], random_stats["mean"]),
        "best_over_static": _gain(best_stats["mean"], static_stats["mean"]),
    }


#: Each fitness's name and unit, as the CLI, the figures and the report word it.
FITNESS_UNITS = {
    "coverage": ("coverage", "m²"),
    "coverage_mean": ("coverage averaged over the episode", "m²"),
    "idleness": ("minus mean idleness", "s"),
    "idleness_worst": ("minus worst idleness", "s"),
    "detection": ("minus mean time to detection", "s"),
}


def _gain(a: float, b: float) -> float:
    """How much better ``a`` is than ``b``, as a fraction of ``b``'s size (fitnesses may be
    negative: minus an idleness)."""
    return (a - b) / abs(b)


def _generation_episodes(cfg: Config, population: int) -> int:
    """The episodes one generation of ``population`` genomes flies (in every world)."""
    e = cfg.evolution
    return population * e.episodes_per_eval * max(1, len(e.worlds))


def _episodes_spent(state: dict[str, Any]) -> int:
    history = state["history"]
    return history[-1].evaluations if history else 0


def _goes_on(cfg: Config, state: dict[str, Any], population: int) -> bool:
    """Whether another generation of ``population`` runs: within ``evolution.budget``
    episodes where one is set, else up to ``evolution.generations``."""
    e = cfg.evolution
    if e.budget:
        return _episodes_spent(state) + _generation_episodes(cfg, population) <= e.budget
    return state["generation"] < e.generations


def _reselect(cfg: Config, state: dict[str, Any], backend: Backend) -> dict[str, Any]:
    """Makes the generation best with the best fitness on ``evolution.reselect`` fresh
    episodes the run's best (its fitness: that score); returns what the summary says."""
    bests = state["generation_bests"]
    scores = reselect_fitness(cfg, np.array([b["genome"] for b in bests]), backend)
    pick = int(np.argmax(scores))
    state["best"] = {
        "genome": np.asarray(bests[pick]["genome"], dtype=np.float64),
        "fitness": float(scores[pick]),
        "generation": pick,
    }
    return {
        "episodes": cfg.evolution.reselect,
        "generation": pick,
        "fitness": [float(f) for f in scores],
    }


def evolve(
    cfg: Config,
    out: str | Path,
    resume: bool = False,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    backend: Backend | None = None,
    on_episodes: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Runs (or resumes) an evolution into ``out`` and returns its summary.

    ``should_stop`` is asked after every whole generation; when it says yes the run stops
    with ``Interrupted``, its checkpoint that of the generation just written. A write that
    fails (a full disk, a read-only directory) stops the run with ``RunError``, the last
    checkpoint intact. ``backend`` runs the episodes (this machine's cores by default, or
    a ``physfield.distributed.DaskBackend``); the files are the same on any backend, and a
    run may be resumed on another. A cluster that fails stops the run with
    ``ClusterError``, the last checkpoint intact. ``on_episodes`` is called as episodes
    finish with the number of the run's generation episodes done so far."""
    out = Path(out)
    run = RunDir(out)
    run.refuse_if_locked()
    if prepare_run(cfg, out, resume):
        return json.loads((out / SUMMARY).read_text())
    out.mkdir(parents=True, exist_ok=True)
    with run.lock():
        try:
            return _evolve_locked(
                cfg, out, resume, on_generation, should_stop, backend or LocalBackend(), on_episodes
            )
        except ClusterError as err:
            raise ClusterError(
                f"{err.message}; the last checkpoint is intact", scheduler=err.scheduler, run=out
            ) from None
        except OSError as err:
            problem = f"cannot write ({err.strerror or err}); the last checkpoint is intact"
            raise RunError("out", out, problem, resumable=True) from None


def _evolve_locked(
    cfg: Config,
    out: Path,
    resume: bool,
    on_generation: Callable[[GenerationRecord], None] | None,
    should_stop: Callable[[], bool] | None,
    backend: Backend,
    on_episodes: Callable[[int], None] | None,
) -> dict[str, Any]:
    e = cfg.evolution
    checkpoint = out / CHECKPOINT
    # Read (and check) the checkpoint before writing anything: a bad one changes nothing.
    restored = (
        restore_state(checkpoint, cfg, make_optimizer(cfg))
        if resume and checkpoint.exists()
        else None
    )
    toml = cfg.to_toml().encode()
    atomic_write(out / CONFIG, lambda f: f.write(toml))
    if restored is not None:
        state = restored
        write_run_files(out, cfg, state)  # heal files a kill left a generation ahead
    else:
        state = {
            "config_hash": cfg.fingerprint(),
            "generation": 0,
            "optimizer": make_optimizer(cfg),
            "history": [],
            "best": {"genome": np.zeros(genome_size(cfg)), "fitness": -np.inf, "generation": -1},
            "generation_bests": [],
            "wall_seconds": 0.0,
        }
    started = time.perf_counter() - state["wall_seconds"]
    optimizer: Optimizer = state["optimizer"]
    while _goes_on(cfg, state, optimizer.population):
        g = state["generation"]
        population = optimizer.ask()
        spent = _episodes_spent(state)
        before = spent // max(1, len(e.worlds))
        progress = None if on_episodes is None else (lambda n, b=before: on_episodes(b + n))
        seeds = generation_seeds(e.seed, g, e.episodes_per_eval)
        fitness = generation_fitness(cfg, population, g, seeds, backend, progress)
        optimizer.tell(population, fitness)
        top = int(np.argmax(fitness))
        state["generation_bests"].append(
            {"genome": population[top].copy(), "fitness": float(fitness[top])}
        )
        if g > 0 and stage_seconds(cfg, g) != stage_seconds(cfg, g - 1):
            # A longer stage's fitness is on another scale: the best starts again there.
            state["best"] = {
                "genome": state["best"]["genome"],
                "fitness": -np.inf,
                "generation": -1,
            }
        if fitness[top] > state["best"]["fitness"]:
            state["best"] = {
                "genome": population[top].copy(),
                "fitness": float(fitness[top]),
                "generation": g,
            }
        state["wall_seconds"] = time.perf_counter() - started
        record = GenerationRecord(
            generation=g,
            evaluations=spent + _generation_episodes(cfg, len(population)),
            min=float(fitness.min()),
            mean=float(fitness.mean()),
            max=float(fitness.max()),
            std=float(fitness.std()),
            best_so_far=state["best"]["fitness"],
            wall_seconds=state["wall_seconds"],
        )
        state["history"].append(record)
        state["generation"] = g + 1
        write_run_files(out, cfg, state)
        if on_generation:
            on_generation(record)
        if should_stop and should_stop() and _goes_on(cfg, state, optimizer.population):
            raise Interrupted(out, g)

    reselected = None
    if e.reselect and state["generation_bests"]:
        reselected = _reselect(cfg, state, backend)
        write_run_files(out, cfg, state)
    summary = _summary(cfg, state["best"]["genome"], backend)
    if reselected is not None:
        summary["reselect"] = reselected
    summary["wall_seconds"] = time.perf_counter() - started
    text = json.dumps(summary, indent=2).encode()
    atomic_write(out / SUMMARY, lambda f: f.write(text))
    return summary
