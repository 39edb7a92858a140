"""Search algorithms behind one ask/tell interface (as in pycma), so the evolution loop,
logging and checkpoints are written once.

Both maximise fitness. Each saves its state as JSON-ready scalars plus plain float arrays
(``save_state`` / ``load_state``), so a checkpoint needs no pickle: the GA stores its next
population and its NumPy generator's state (a dict of ints); CMA-ES stores every ``tell``
so far and is rebuilt by replaying them through a fresh pycma optimizer, which gives its
exact state back, since pycma's sampling depends only on its seed and what it was told.
"""

from __future__ import annotations

import math
import warnings
from fractions import Fraction
from typing import Any, Protocol

import numpy as np

from physfield import streams

__all__ = ["CMAES", "GeneticAlgorithm", "Optimizer", "elite_count", "roulette_probabilities"]


class Optimizer(Protocol):
    """Proposes a population, then learns from its fitness."""

    #: The size of the population the next ``ask`` proposes.
    population: int

    def ask(self) -> np.ndarray:
        """The next population, shape (population, genome size)."""
        ...

    def tell(self, population: np.ndarray, fitness: np.ndarray) -> None:
        """The fitness (higher is better) of each row of the population just asked for."""
        ...

    def save_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The state after the last ``tell``: JSON-ready scalars, and float arrays."""
        ...

    def load_state(self, scalars: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restores what ``save_state`` gave, on a freshly built optimizer of the same
        settings; raises ``ValueError`` on a state that does not fit."""
        ...


def roulette_probabilities(fitness: np.ndarray) -> np.ndarray:
    """Selection probabilities proportional to fitness.

    Negative fitness is shifted so the worst individual gets zero weight; when every weight
    is zero (all individuals equal) the choice is uniform.
    """
    f = np.asarray(fitness, dtype=np.float64)
    weights = f - f.min() if f.min() < 0 else f.copy()
    total = weights.sum()
    if not np.isfinite(total) or total <= 0:
        return np.full(len(f), 1.0 / len(f))
    return weights / total


def elite_count(selectivity: float, population: int) -> int:
    """``ceil(selectivity · population)``, exactly: on the decimal the user wrote, not its
    binary float, so 0.07 × 100 gives 7 (the float product 7.000000000000001 would give 8)."""
    return min(population, math.ceil(Fraction(repr(float(selectivity))) * population))


class GeneticAlgorithm:
    """The paper's GA (docs/model.md).

    First population ~ N(0, 1). Each generation: the best ``ceil(selectivity · P)`` pass
    unchanged; every other child takes two roulette-wheel parents, uniform crossover, and
    mutates each gene with probability ``mutation_rate`` by adding N(0, ``mutation_sigma``).
    """

    def __init__(
        self,
        genome_size: int,
        population: int = 50,
        selectivity: float = 0.05,
        mutation_rate: float = 0.01,
        mutation_sigma: float = 0.5,
        seed: int = 0,
    ) -> None:
        if population < 2:
            raise ValueError(f"population: must be at least 2, got {population}")
        self.genome_size = genome_size
        self.population = population
        self.elites = elite_count(selectivity, population)
        self.mutation_rate = mutation_rate
        self.mutation_sigma = mutation_sigma
        self.rng = streams.rng(seed, streams.GA)
        self._next = self.rng.standard_normal((population, genome_size))

    def ask(self) -> np.ndarray:
        return self._next.copy()

    def tell(self, population: np.ndarray, fitness: np.ndarray) -> None:
        fitness = np.asarray(fitness, dtype=np.float64)
        order = np.argsort(-fitness, kind="stable")
        elites = population[order[: self.elites]]
        children = self.population - self.elites
        p = roulette_probabilities(fitness)
        mothers = population[self.rng.choice(self.population, children, p=p)]
        fathers = population[self.rng.choice(self.population, children, p=p)]
        from_mother = self.rng.random((children, self.genome_size)) < 0.5
        kids = np.where(from_mother, mothers, fathers)
        mutate = self.rng.random((children, self.genome_size)) < self.mutation_rate
        kids = kids + mutate * self.rng.normal(0.0, self.mutation_sigma, kids.shape)
        self._next = np.vstack([elites, kids])

    def save_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"rng": self.rng.bit_generator.state}, {"next": self._next.copy()}

    def load_state(self, scalars: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        nxt = np.asarray(arrays["next"], dtype=np.float64)
        if nxt.shape != (self.population, self.genome_size):
            raise ValueError(
                f"next population has shape {nxt.shape}, "
                f"expected {(self.population, self.genome_size)}"
            )
        self.rng.bit_generator.state = scalars["rng"]
        self._next = nxt


#: pycma's stop rules that fire when a generation's genomes all score the same.
_FLAT_STOPS = {"tolfun", "tolfunhist", "tolflatfitness"}


class CMAES:
    """CMA-ES from the ``cma`` (pycma) library, maximising fitness, with ``restarts``.

    A run restarts from scratch when pycma's own stop rules fire (but not for equal
    fitness) or when its best fitness has not risen for ``patience`` generations, while
    restarts are left. ``ipop`` doubles the population at each restart (Auger & Hansen
    2005); ``bipop`` also runs small populations with smaller steps, as long as they have
    spent fewer evaluations than the large ones (Hansen 2009): size
    ``⌊λ₀ (½ λ_large / λ₀)^(u²)⌋``, step ``σ₀ 10^(−2u)``, u uniform in [0, 1) from the
    run's own stream. Every decision depends only on what was
    told, so replaying the tells rebuilds the state.
    """

    def __init__(
        self,
        genome_size: int,
        population: int = 50,
        sigma: float = 1.0,
        seed: int = 0,
        restarts: int = 0,
        regime: str = "ipop",
        patience: int = 5,
    ) -> None:
        if population < 2:
            raise ValueError(f"population: must be at least 2, got {population}")
        if regime not in ("ipop", "bipop"):
            raise ValueError(f"regime: must be ipop or bipop, got {regime!r}")
        with warnings.catch_warnings():
            # pycma warns when matplotlib is missing; plotting is not used here.
            warnings.simplefilter("ignore")
            import cma

        self._cma = cma
        self.genome_size, self.first_population = genome_size, population
        self.sigma, self.seed = sigma, seed
        self.restarts, self.restarts_left = restarts, restarts
        self.regime, self.patience = regime, patience
        self._rng = streams.rng(seed, streams.CMA_RESTARTS)
        self._large, self._spent = population, {"large": 0, "small": 0}
        self._regime_now = "large"
        self._runs = 0
        self._start(population, sigma)
        self._asked: list[np.ndarray] | None = None
        # Every (population, fitness) told so far: the state, replayed on load.
        self._told: list[tuple[np.ndarray, np.ndarray]] = []

    def _start(self, population: int, sigma: float) -> None:
        """A fresh run of ``population`` from the origin (each run its own pycma seed)."""
        options = {"popsize": population, "seed": self.seed + 1 + 7919 * self._runs, "verbose": -9}
        self.es = self._cma.CMAEvolutionStrategy(np.zeros(self.genome_size), sigma, options)
        self.population = population
        self._runs += 1
        self._run_best, self._stalled = -np.inf, 0

    def _restart(self) -> None:
        self.restarts_left -= 1
        small_turn = self._spent["small"] < self._spent["large"]
        if self.regime == "bipop" and small_turn:
            u = float(self._rng.random())
            size = int(
                self.first_population * (0.5 * self._large / self.first_population) ** (u * u)
            )
            self._regime_now = "small"
            self._start(max(2, size), self.sigma * 10.0 ** (-2.0 * u))
        else:
            self._large *= 2
            self._regime_now = "large"
            self._start(self._large, self.sigma)

    def ask(self) -> np.ndarray:
        if self._asked is None:
            self._asked = self.es.ask()
        return np.array(self._asked)

    def tell(self, population: np.ndarray, fitness: np.ndarray) -> None:
        """Scores ``population``, which must be what ``ask`` proposed: CMA-ES updates its
        distribution from its own samples (another population would bias it)."""
        if self._asked is None:
            raise ValueError("population: tell() came before ask()")
        if not np.array_equal(np.asarray(population, dtype=np.float64), np.array(self._asked)):
            raise ValueError("population: is not the population ask() proposed")
        fitness = np.asarray(fitness, dtype=np.float64)
        if fitness.shape != (self.population,):
            raise ValueError(f"fitness: must have shape ({self.population},), got {fitness.shape}")
        # pycma minimises: hand it the negated fitness of exactly what it proposed.
        self.es.tell(self._asked, list(-fitness))
        self._told.append((np.array(self._asked), fitness.copy()))
        self._asked = None
        if self.restarts_left > 0:
            self._spent[self._regime_now] += self.population
            best = float(fitness.max())
            if best > self._run_best:
                self._run_best, self._stalled = best, 0
            else:
                self._stalled += 1
            # Equal fitness is no reason: worlds whose first generations score every
            # genome the same (nothing found yet) would restart before they begin.
            stopped = set(self.es.stop()) - _FLAT_STOPS
            if self._stalled >= self.patience or stopped:
                self._restart()

    def save_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        if self.restarts:
            # Populations of several sizes: every row in one array, with the sizes.
            rows = [p for p, _ in self._told]
            populations = (
                np.vstack(rows) if rows else np.zeros((0, self.genome_size), dtype=np.float64)
            )
            fitness = np.concatenate([f for _, f in self._told]) if rows else np.zeros(0)
            sizes = [len(p) for p in rows]
            return {"tells": len(rows), "sizes": sizes}, {
                "populations": populations,
                "fitness": fitness,
            }
        shape = (len(self._told), self.population)
        populations = np.array([p for p, _ in self._told]).reshape(*shape, self.genome_size)
        fitness = np.array([f for _, f in self._told]).reshape(shape)
        return {"tells": len(self._told)}, {"populations": populations, "fitness": fitness}

    def load_state(self, scalars: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        populations = np.asarray(arrays["populations"], dtype=np.float64)
        fitness = np.asarray(arrays["fitness"], dtype=np.float64)
        tells = int(scalars["tells"])
        if self.restarts:
            sizes = [int(n) for n in scalars.get("sizes", [])]
            total = sum(sizes)
            if (
                len(sizes) != tells
                or populations.shape != (total, self.genome_size)
                or (fitness.shape != (total,))
            ):
                raise ValueError(f"{tells} tells do not match arrays of shape {populations.shape}")
            ends = np.cumsum(sizes)
            told = list(
                zip(np.split(populations, ends[:-1]), np.split(fitness, ends[:-1]), strict=True)
            )
        else:
            if populations.shape != (tells, self.population, self.genome_size) or (
                fitness.shape != (tells, self.population)
            ):
                raise ValueError(f"{tells} tells do not match arrays of shape {populations.shape}")
            told = list(zip(populations, fitness, strict=True))
        for population, f in told[:tells]:
            asked = self.ask()
            if not np.array_equal(asked, population):
                raise ValueError("replayed CMA-ES proposals differ from the recorded ones")
            self.tell(asked, f)
