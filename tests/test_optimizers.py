"""The optimizers: the paper's GA operators, and both searches on a known function."""

from __future__ import annotations

import numpy as np
import pytest

from physfield.optimizers import CMAES, GeneticAlgorithm, roulette_probabilities


def test_elitism_keeps_the_best_unchanged() -> None:
    ga = GeneticAlgorithm(19, population=50, selectivity=0.05, seed=1)
    population = ga.ask()
    fitness = np.random.default_rng(0).uniform(0, 100, 50)
    ga.tell(population, fitness)
    best3 = population[np.argsort(-fitness)[:3]]
    assert ga.elites == 3
    np.testing.assert_array_equal(ga.ask()[:3], best3)


def test_roulette_probabilities() -> None:
    np.testing.assert_allclose(roulette_probabilities([1, 2, 3, 4]), [0.1, 0.2, 0.3, 0.4])
    # Negative fitness is shifted so the worst gets nothing.
    np.testing.assert_allclose(roulette_probabilities([-2, 0, 2]), [0, 1 / 3, 2 / 3])
    # All equal (zero) weights: a uniform choice, never a division by zero.
    np.testing.assert_allclose(roulette_probabilities([0, 0, 0, 0]), [0.25] * 4)
    np.testing.assert_allclose(roulette_probabilities([-5, -5]), [0.5, 0.5])


def test_parents_are_drawn_in_proportion_to_fitness() -> None:
    # Individual i carries the gene value i everywhere; without mutation every child gene
    # comes from a roulette-drawn parent, so value frequencies follow the probabilities.
    n, d = 8, 19
    fitness = np.arange(1.0, n + 1)
    ga = GeneticAlgorithm(d, population=n, selectivity=0.0, mutation_rate=0.0, seed=3)
    population = np.repeat(np.arange(n, dtype=float)[:, None], d, axis=1)
    counts = np.zeros(n)
    for _ in range(3000):  # 48 000 parent draws: sd of a frequency < 0.002
        ga.tell(population, fitness)
        counts += np.bincount(ga.ask().ravel().astype(int), minlength=n)
    np.testing.assert_allclose(counts / counts.sum(), fitness / fitness.sum(), atol=0.01)


def test_mutation_rate_over_many_draws() -> None:
    ga = GeneticAlgorithm(19, population=200, selectivity=0.0, mutation_rate=0.01, seed=4)
    population = np.zeros((200, 19))
    mutated = 0
    for _ in range(50):
        ga.tell(population, np.ones(200))
        mutated += np.count_nonzero(ga.ask())
    genes = 50 * 200 * 19
    # Binomial(190 000, 0.01): mean 1900, sd ≈ 43.
    assert abs(mutated - 0.01 * genes) < 5 * np.sqrt(genes * 0.01 * 0.99)


def test_mutation_step_has_the_configured_sigma() -> None:
    ga = GeneticAlgorithm(19, population=500, selectivity=0.0, mutation_rate=1.0, seed=5)
    ga.tell(np.zeros((500, 19)), np.ones(500))
    assert ga.ask().std() == pytest.approx(0.5, rel=0.03)


def sphere(x: np.ndarray) -> np.ndarray:
    return -((x - 1.0) ** 2).sum(axis=1)


@pytest.mark.parametrize(
    "make", [lambda: GeneticAlgorithm(19, 50, seed=6), lambda: CMAES(19, 20, seed=6)]
)
def test_optimizer_improves_steadily_on_a_sphere(make) -> None:  # type: ignore[no-untyped-def]
    opt = make()
    best_so_far = []
    best = -np.inf
    for _ in range(60):
        x = opt.ask()
        f = sphere(x)
        opt.tell(x, f)
        best = max(best, f.max())
        best_so_far.append(best)
    first, tenth, last = best_so_far[0], best_so_far[9], best_so_far[-1]
    assert first < tenth < last
    assert last > 0.2 * first  # at least 5x closer to the optimum (fitness is -distance²)


def test_population_below_two_is_refused() -> None:
    with pytest.raises(ValueError, match="population"):
        GeneticAlgorithm(19, population=1)


@pytest.mark.parametrize(
    ("selectivity", "population", "elites"),
    [
        (0.07, 100, 7),
        (0.05, 60, 3),
        (0.05, 50, 3),
        (0.1, 30, 3),
        (0.3, 10, 3),
        (0.07, 300, 21),
        (0.29, 100, 29),
        (0.57, 100, 57),
        (0.0, 50, 0),
        (1.0, 7, 7),
        (0.01, 50, 1),
    ],
)
def test_elite_count_is_exact(selectivity: float, population: int, elites: int) -> None:
    from physfield.optimizers import elite_count

    assert elite_count(selectivity, population) == elites
    ga = GeneticAlgorithm(3, population=population, selectivity=selectivity)
    assert ga.elites == elites


def test_cmaes_tell_takes_only_the_population_it_proposed() -> None:
    es = CMAES(genome_size=3, population=4, seed=1)
    with pytest.raises(ValueError, match="before ask"):
        es.tell(np.zeros((4, 3)), np.zeros(4))
    population = es.ask()
    with pytest.raises(ValueError, match="not the population ask"):
        es.tell(population + 1.0, np.zeros(4))
    with pytest.raises(ValueError, match="fitness: must have shape"):
        es.tell(population, np.zeros(3))
    es.tell(population, -np.square(population).sum(axis=1))
    assert not np.array_equal(es.ask(), population)


@pytest.mark.parametrize("regime", ["ipop", "bipop"])
def test_cmaes_restarts_when_it_stalls_with_the_regimes_population(regime: str) -> None:
    # A fitness that only falls: every `patience` generations the run starts again.
    es = CMAES(genome_size=3, population=4, seed=2, restarts=3, regime=regime, patience=2)
    noise = np.random.default_rng(0)
    sizes = []
    for k in range(10):
        x = es.ask()
        sizes.append(len(x))
        es.tell(x, -10.0 * k - noise.random(len(x)))
    if regime == "ipop":
        assert sizes == [4, 4, 4, 8, 8, 8, 16, 16, 16, 32]
    else:
        # The first run counts as large: a small run (at most the first's size) comes
        # next, and large runs (twice the last large) whenever the small ones have spent
        # as much.
        assert sizes[:3] == [4, 4, 4] and 2 <= sizes[3] <= 4 and 8 in sizes, sizes
        assert 16 not in sizes, sizes
    assert es.restarts_left == 0
    # The state is the tells: a fresh optimizer replays them to the same proposals.
    state, upcoming = es.save_state(), es.ask()
    again = CMAES(genome_size=3, population=4, seed=2, restarts=3, regime=regime, patience=2)
    again.load_state(*state)
    np.testing.assert_array_equal(again.ask(), upcoming)


def test_cmaes_without_restarts_keeps_its_checkpoint_shape() -> None:
    es = CMAES(genome_size=3, population=4, seed=2)
    for _ in range(2):
        x = es.ask()
        es.tell(x, np.zeros(4))
    scalars, arrays = es.save_state()
    assert scalars == {"tells": 2} and arrays["populations"].shape == (2, 4, 3)


def test_cmaes_does_not_restart_on_a_flat_start() -> None:
    # Nothing found yet: every genome scores the same, as in a target world's first
    # generations. Only `patience` generations without a rise restart the run.
    es = CMAES(genome_size=3, population=4, seed=2, restarts=3, patience=4)
    sizes = []
    for _ in range(6):
        x = es.ask()
        sizes.append(len(x))
        es.tell(x, np.full(len(x), -600.0))
    assert sizes == [4, 4, 4, 4, 4, 8], sizes
