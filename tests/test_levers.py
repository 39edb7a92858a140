"""The options evolution that wins is built from (docs/evolution.md): how agents read the
field, the worst idleness as fitness, a risk-aware aggregate over seeds and a schedule of
episode lengths; each off by default, each refused by name where it cannot hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.evolve import evolve
from physfield.fitness import aggregate, stage_seconds
from physfield.rundir import RunDir

RULE = {
    "controller.kind": "coverage-field",
    "controller.coverage_field.covered_weight": 0.0,
    "controller.coverage_field.uncovered_weight": -100.0,
    "controller.coverage_field.scale_uncovered": True,
}
SHARP = {
    "field.combine": "sharpened",
    "field.speed": "full",
    "agents.noise": 0.2,
    "policy.field_update_interval": 0.1,
}


def test_the_field_read_sharpened_keeps_covering_floor_plans() -> None:
    # The hand rule's weights read as the paper's force and read sharpened, 3 plans.
    cfg = pf.Config.preset("rooms").with_overrides({**RULE, "episode.duration": 120.0})
    force = [pf.simulate(cfg, None, seed=s).coverage_fraction for s in range(3)]
    sharp = [
        pf.simulate(cfg.with_overrides(SHARP), None, seed=s).coverage_fraction for s in range(3)
    ]
    assert np.mean(sharp) > np.mean(force) + 0.03, (sharp, force)


def test_the_defaults_read_the_field_as_the_paper_does() -> None:
    f = pf.Config().field
    assert (f.combine, f.speed, f.endgame) == ("sum", "scaled", 0.0)
    e = pf.Config().evolution
    assert (e.aggregate, e.duration_schedule, e.fitness) == ("mean", (), "coverage")


@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"field.combine": "blend"}, "field.combine"),
        ({"field.sharpness": -1.0}, "field.sharpness: must be in [0, 64]"),
        ({"field.endgame": 0.8}, "field.endgame: the end game is part of the sharpened sum"),
        ({"field.endgame": 1.5, "field.combine": "sharpened"}, "field.endgame: must be in [0, 1]"),
        ({"field.endgame_weight": 5.0}, "field.endgame_weight: must be in [-100, 0]"),
        ({"field.combine": "sharpened", "field.solver": "split"}, "field.combine"),
        ({"evolution.fitness": "worst"}, "evolution.fitness"),
        ({"evolution.aggregate": "median"}, "evolution.aggregate"),
        ({"evolution.cvar_fraction": 0.0}, "evolution.cvar_fraction"),
        ({"evolution.duration_schedule": [[0, 10.0], [0, 30.0]]}, "generations must ascend"),
        ({"evolution.duration_schedule": [[0, 10.0], [5, 20.0]]}, "its last stage must be"),
        ({"evolution.restarts": 2}, 'evolution.restarts: needs optimizer = "cma"'),
        ({"evolution.budget": 10}, "evolution.budget: must be 0 or at least one generation"),
        ({"evolution.restart_regime": "sep"}, "evolution.restart_regime"),
    ],
)
def test_a_bad_lever_is_refused_by_name(overrides: dict[str, object], words: str) -> None:
    with pytest.raises(pf.ConfigError) as err:
        pf.Config.preset("paper-30s").with_overrides(overrides)
    assert words in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_worst_idleness_is_a_fitness_and_scores_minus_the_worst() -> None:
    cfg = pf.Config.preset("patrol").with_overrides(
        {"episode.duration": 60.0, "evolution.fitness": "idleness_worst"}
    )
    genome = np.random.default_rng(1).standard_normal(pf.genome_size(cfg))
    scores = pf.evaluate(cfg, genome[None], seeds=[4, 5])[0]
    worst = [pf.simulate(cfg, genome, seed=s).idleness_worst for s in (4, 5)]
    assert np.array_equal(scores, -np.array(worst))


def test_cvar_is_the_mean_of_the_worst_share_of_a_genomes_episodes() -> None:
    scores = np.array([[1.0, 5.0, 3.0, 2.0], [4.0, 4.0, 4.0, 0.0]])
    assert np.array_equal(aggregate(scores, "mean", 0.25), scores.mean(axis=1))
    assert np.array_equal(aggregate(scores, "cvar", 0.25), [1.0, 0.0])
    assert np.array_equal(aggregate(scores, "cvar", 0.5), [1.5, 2.0])
    assert np.array_equal(aggregate(scores, "cvar", 1.0), scores.mean(axis=1))


def test_a_schedule_scores_the_first_generations_on_shorter_episodes(tmp_path: Path) -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides(
        {
            "evolution.population": 6,
            "evolution.generations": 4,
            "evolution.test_seeds": 2,
            "evolution.duration_schedule": [[0, 5.0], [2, 30.0]],
        }
    )
    assert [stage_seconds(cfg, g) for g in range(4)] == [5.0, 5.0, 30.0, 30.0]
    evolve(cfg, tmp_path / "run")
    history = (tmp_path / "run" / "history.csv").read_text().splitlines()[1:]
    best = [float(line.split(",")[6]) for line in history]
    # Five-second episodes cover a few m², thirty-second ones many more; the best is one
    # of the generations scored on the whole episode.
    assert max(best[:2]) < min(best[2:])
    genome = RunDir(tmp_path / "run").best_genome()
    bests = np.load(tmp_path / "run" / "history.npz")["genomes"]
    assert any(np.array_equal(genome, bests[g]) for g in (2, 3))
    # The same run stopped in its first stage and resumed gives the same best genome.
    again = tmp_path / "again"
    with pytest.raises(pf.Interrupted):
        evolve(cfg, again, should_stop=lambda: True)
    evolve(cfg, again, resume=True)
    assert (again / "best.npz").read_bytes() == (tmp_path / "run" / "best.npz").read_bytes()


def test_a_mixture_of_worlds_scores_each_against_its_reference(tmp_path: Path) -> None:
    from physfield.fitness import mixture, mixture_fitness, normalised

    cfg = pf.Config.preset("coverage-sharp").with_overrides(
        {
            "episode.duration": 20.0,
            "evolution.population": 4,
            "evolution.generations": 2,
            "evolution.test_seeds": 2,
            "evolution.episodes_per_eval": 2,
            "evolution.worlds": [{"preset": "paper-30s", "weight": 1.0}, {"preset": "patrol"}],
        }
    )
    worlds = mixture(cfg)
    assert [w.episode.duration for w, _ in worlds] == [30.0, 600.0]
    assert all(w.field.combine == "sharpened" and w.policy == cfg.policy for w, _ in worlds)
    assert worlds[1][0].evolution.fitness == "idleness"  # each world keeps its own measure
    named = cfg.with_overrides(
        {"evolution.worlds": [{"preset": "patrol", "fitness": "idleness_worst"}]}
    )
    assert mixture(named)[0][0].evolution.fitness == "idleness_worst"  # unless it names one
    assert np.array_equal(normalised(np.array([50.0, 200.0]), 100.0), [0.5, 2.0])
    assert np.array_equal(normalised(np.array([-50.0, -200.0]), -100.0), [2.0, 0.5])
    population = np.random.default_rng(3).standard_normal((4, pf.genome_size(cfg)))
    fitness = mixture_fitness(cfg, population, 0, pf.backend.LocalBackend())
    assert fitness.shape == (4,) and np.isfinite(fitness).all() and (fitness > 0).all()
    evolve(cfg, tmp_path / "mix")
    assert (tmp_path / "mix" / "best.npz").exists()
    with pytest.raises(pf.ConfigError, match=r"evolution\.worlds: preset 'attic'"):
        cfg.with_overrides({"evolution.worlds": [{"preset": "attic"}]})
    with pytest.raises(pf.ConfigError, match=r"evolution\.reference"):
        cfg.with_overrides({"evolution.reference": "physfield"})


def test_coverage_mean_is_the_covered_area_averaged_over_the_episode_each_second() -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides(
        {"episode.duration": 10.0, "evolution.fitness": "coverage_mean"}
    )
    genome = np.random.default_rng(4).standard_normal(pf.genome_size(cfg))
    score = pf.evaluate(cfg, genome[None], seeds=[7])[0, 0]
    ep = pf.simulate(cfg, genome, seed=7)
    # Sampled every whole second.
    at = range(1, 11)
    samples = [ep.coverage_curve[int(np.argmin(np.abs(ep.times - t)))] for t in at]
    assert score == pytest.approx(np.mean(samples))
    assert 0 < score < ep.coverage_m2  # covering takes time: the mean is below the end


def test_restarts_grow_the_population_within_a_budget_in_episodes(tmp_path: Path) -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides(
        {
            "episode.duration": 5.0,
            "evolution.optimizer": "cma",
            "evolution.population": 4,
            "evolution.test_seeds": 2,
            "evolution.restarts": 2,
            "evolution.restart_patience": 1,
            "evolution.budget": 30,
        }
    )
    summary = evolve(cfg, tmp_path / "run")
    history = (tmp_path / "run" / "history.csv").read_text().splitlines()[1:]
    spent = [int(line.split(",")[1]) for line in history]
    # 4 + 4 (or a restart at 8) ... never past the budget, and the next would not fit.
    assert spent[-1] <= 30 and spent == sorted(spent) and spent[0] == 4, spent
    sizes = np.diff([0, *spent])
    assert set(sizes) <= {4, 8, 16} and 30 - spent[-1] < sizes[-1] * 2, sizes
    assert summary["best"]["mean"] > 0
    # Stopped after its first generation and resumed, the run ends in the same files.
    again = tmp_path / "again"
    with pytest.raises(pf.Interrupted):
        evolve(cfg, again, should_stop=lambda: True)
    evolve(cfg, again, resume=True)
    assert (again / "best.npz").read_bytes() == (tmp_path / "run" / "best.npz").read_bytes()
    assert (again / "history.npz").read_bytes() == (tmp_path / "run" / "history.npz").read_bytes()


def test_a_predicted_flight_changes_an_evasive_search_and_nothing_else() -> None:
    cfg = pf.Config.preset("targets-evasive-sharp").with_overrides(
        {"episode.duration": 30.0, "episode.stop": "duration"}
    )
    genome = np.random.default_rng(3).standard_normal(pf.genome_size(cfg))
    flight = cfg.with_overrides({"targets.predict_flight": True})
    walk_run = pf.simulate(cfg, genome, seed=2)
    flight_run = pf.simulate(flight, genome, seed=2)
    # The network reads the belief, so the agents fly elsewhere.
    assert not np.array_equal(walk_run.trajectory, flight_run.trajectory)
    # On drifting targets the option does nothing: their belief already follows them.
    drift = pf.Config.preset("targets-sharp").with_overrides({"episode.duration": 20.0})
    on = drift.with_overrides({"targets.predict_flight": True})
    g = np.random.default_rng(4).standard_normal(pf.genome_size(drift))
    assert np.array_equal(
        pf.simulate(drift, g, seed=1).trajectory, pf.simulate(on, g, seed=1).trajectory
    )


def test_reselect_keeps_the_generation_best_that_scores_best_on_fresh_episodes(
    tmp_path: Path,
) -> None:
    from physfield.backend import LocalBackend
    from physfield.fitness import reselect_fitness

    cfg = pf.Config.preset("paper-30s").with_overrides(
        {
            "episode.duration": 5.0,
            "evolution.optimizer": "cma",
            "evolution.population": 4,
            "evolution.generations": 4,
            "evolution.test_seeds": 2,
            "evolution.reselect": 3,
        }
    )
    run = tmp_path / "run"
    summary = evolve(cfg, run)
    history = np.load(run / "history.npz")
    best = np.load(run / "best.npz")
    # Every generation's best, scored again on 3 episodes of their own: the top one wins.
    again = reselect_fitness(cfg, history["genomes"], LocalBackend())
    pick = int(np.argmax(again))
    assert summary["reselect"]["generation"] == pick == int(best["generation"])
    assert summary["reselect"]["fitness"] == pytest.approx(list(again))
    np.testing.assert_array_equal(best["genome"], history["genomes"][pick])
    assert float(best["fitness"]) == again[pick]
    # The episodes are not the generations' own: their scores differ from the training's.
    assert not np.allclose(again, history["fitness"])
    # A finished run resumed chooses the same again.
    before = (run / "best.npz").read_bytes()
    evolve(cfg, run, resume=True)
    assert (run / "best.npz").read_bytes() == before
