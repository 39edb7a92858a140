"""How a generation's population is scored (docs/evolution.md): the problem, apart from
the search that proposes it (as in EvoTorch). Each genome's episodes, on the generation's
common seeds, give its fitness by their mean or the mean of its worst share (``cvar``), on
the episode length of its stage of ``evolution.duration_schedule``, or on a mixture of
worlds (``evolution.worlds``), each over a reference controller's score."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from physfield import streams
from physfield.backend import Backend
from physfield.config import Config
from physfield.genomes import reading_of

__all__ = [
    "aggregate",
    "generation_fitness",
    "mixture",
    "mixture_fitness",
    "normalised",
    "reselect_fitness",
    "stage_config",
    "stage_seconds",
]


def generation_fitness(
    cfg: Config,
    population: np.ndarray,
    generation: int,
    seeds: np.ndarray,
    backend: Backend,
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """Each genome's fitness in generation ``generation``: on the mixture of worlds, where
    the config names one; else on ``seeds`` at its stage's episode length."""
    e = cfg.evolution
    if e.worlds:
        return mixture_fitness(cfg, population, generation, backend, progress)
    seconds = stage_seconds(cfg, generation)
    staged = cfg if seconds == cfg.episode.duration else stage_config(cfg, seconds)
    scores = backend.evaluate(staged, population, seeds, progress=progress)
    return aggregate(scores, e.aggregate, e.cvar_fraction)


def stage_seconds(cfg: Config, generation: int) -> float:
    """The episode length generation ``generation`` is scored on: the duration schedule's
    stage (``evolution.duration_schedule``), else ``episode.duration``."""
    seconds = cfg.episode.duration
    for first, stage in cfg.evolution.duration_schedule:
        if generation >= first:
            seconds = stage
    return seconds


def stage_config(cfg: Config, seconds: float) -> Config:
    """``cfg`` with ``seconds``-long episodes (and no schedule, which that length would
    contradict)."""
    return cfg.with_overrides({"episode.duration": seconds, "evolution.duration_schedule": []})


def aggregate(scores: np.ndarray, how: str, fraction: float) -> np.ndarray:
    """Each genome's fitness from its episodes' scores (genomes × episodes): their mean, or
    (``cvar``) the mean of its worst ``fraction`` of them, at least one."""
    if how == "mean":
        return scores.mean(axis=1)
    worst = max(1, math.ceil(fraction * scores.shape[1] - 1e-9))
    return np.sort(scores, axis=1)[:, :worst].mean(axis=1)


def mixture(cfg: Config) -> list[tuple[Config, float]]:
    """The worlds of ``evolution.worlds``: each preset flown by the evolved field on
    ``cfg``'s network and reading of the field, scored by the fitness the world names (its
    preset's own where it names none), with its weight."""
    network = {f"policy.{k}": v for k, v in cfg.policy.model_dump(mode="json").items()}
    network |= reading_of(cfg) | {"controller.kind": "physfield"}
    return [
        (
            Config.preset(w.preset).with_overrides(
                network | ({"evolution.fitness": w.fitness} if w.fitness else {})
            ),
            w.weight,
        )
        for w in cfg.evolution.worlds
    ]


def normalised(fitness: np.ndarray, reference: float) -> np.ndarray:
    """Fitness over a reference's: its ratio where more is better (a positive reference),
    the reference's over it where fitness is minus a cost (a negative one)."""
    if reference > 0:
        return fitness / reference
    if reference < 0:
        return reference / np.minimum(fitness, -1e-12)
    return fitness


def reselect_fitness(cfg: Config, genomes: np.ndarray, backend: Backend) -> np.ndarray:
    """Each genome's fitness on ``evolution.reselect`` episodes of their own stream, at the
    full episode length (on a mixture of worlds, that many in each)."""
    e = cfg.evolution
    if e.worlds:
        return mixture_fitness(
            cfg,
            genomes,
            0,
            backend,
            seeds_of=lambda k: streams.seeds(e.seed, streams.RESELECT, e.reselect, k),
        )
    scores = backend.evaluate(cfg, genomes, streams.seeds(e.seed, streams.RESELECT, e.reselect))
    return aggregate(scores, e.aggregate, e.cvar_fraction)


def mixture_fitness(
    cfg: Config,
    population: np.ndarray,
    generation: int,
    backend: Backend,
    progress: Callable[[int], None] | None = None,
    seeds_of: Callable[[int], np.ndarray] | None = None,
) -> np.ndarray:
    """Each genome's fitness on the mixture of worlds: in each world (its own seeds of this
    generation, or ``seeds_of(world's index)``), its fitness over the reference
    controller's mean on the same seeds, then the weighted mean over the worlds. No world
    outweighs another by its units."""
    e = cfg.evolution
    total, weights, done = np.zeros(len(population)), 0.0, 0
    for k, (world, weight) in enumerate(mixture(cfg)):
        seeds = (
            streams.seeds(e.seed, streams.GENERATION, e.episodes_per_eval, generation, k)
            if seeds_of is None
            else seeds_of(k)
        )
        ref_cfg = world.with_overrides({"controller.kind": e.reference})
        reference = float(backend.evaluate(ref_cfg, None, seeds)[0].mean())
        counted = None if progress is None else (lambda n, d=done: progress(d + n))
        scores = backend.evaluate(world, population, seeds, progress=counted)
        done += scores.size
        total += weight * normalised(aggregate(scores, e.aggregate, e.cvar_fraction), reference)
        weights += weight
    return total / weights
