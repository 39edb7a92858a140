"""Patrol: idleness (how long each place goes unseen) measured on every episode, evolution
scored by it, and a lawnmower that sweeps again when it is done."""

from __future__ import annotations

import numpy as np

import physfield as pf


def _world(**overrides: object) -> pf.Config:
    return pf.Config.preset("patrol").with_overrides({"episode.duration": 120.0, **overrides})


def test_idleness_is_measured_on_every_episode() -> None:
    walk = pf.simulate(_world(**{"controller.kind": "correlated-walk"}), None, seed=3)
    settled = pf.simulate(_world(**{"controller.kind": "repulsive"}), None, seed=3)
    for ep in (walk, settled):
        assert 0.0 < ep.idleness_mean <= ep.idleness_worst <= ep.config.episode.duration
    # Agents that deploy and stop leave most of the area unseen for the whole episode.
    assert settled.idleness_worst == 120.0 and settled.idleness_mean > 1.5 * walk.idleness_mean
    assert {"idleness_mean", "idleness_worst"} <= set(walk.metrics())


def test_a_repeating_lawnmower_patrols_and_a_single_sweep_does_not() -> None:
    long = {"controller.kind": "lawnmower", "episode.duration": 400.0}
    once = pf.simulate(_world(**long, **{"controller.lawnmower.repeat": False}), None, 2)
    again = pf.simulate(_world(**long), None, 2)
    assert again.config.controller.lawnmower.repeat
    assert again.coverage_fraction == once.coverage_fraction == 1.0
    assert again.idleness_mean < 0.5 * once.idleness_mean
    assert again.idleness_worst < once.idleness_worst
    # Sweeping back is flying: the repeating team never stops.
    assert again.distance_flown > 1.5 * once.distance_flown


def test_evolution_can_score_idleness() -> None:
    cfg = _world(**{"episode.duration": 30.0})
    genomes = np.random.default_rng(5).standard_normal((3, pf.genome_size(cfg)))
    scores = pf.evaluate(cfg, genomes, [7, 8])
    eps = [pf.simulate(cfg, genomes[1], seed=s) for s in (7, 8)]
    np.testing.assert_array_equal(scores[1], [-ep.idleness_mean for ep in eps])
    coverage = cfg.model_copy(
        update={"evolution": cfg.evolution.model_copy(update={"fitness": "coverage"})}
    )
    np.testing.assert_array_equal(
        pf.evaluate(coverage, genomes, [7])[:, 0],
        [pf.simulate(coverage, g, seed=7).coverage_m2 for g in genomes],
    )


def test_an_episode_file_keeps_its_idleness(tmp_path) -> None:  # type: ignore[no-untyped-def]
    ep = pf.simulate(_world(**{"episode.duration": 10.0}), None, seed=1)
    back = pf.Episode.load(ep.save(tmp_path / "ep.npz"))
    assert (back.idleness_mean, back.idleness_worst) == (ep.idleness_mean, ep.idleness_worst)


def test_rl_rewards_follow_the_fitness() -> None:
    """Idleness rewards are never positive and coverage rewards never negative (the core's
    test checks they add up to the episode's score)."""
    pytest = __import__("pytest")
    pytest.importorskip("gymnasium")
    from physfield.envs import FieldEnv

    idle = _world(**{"episode.duration": 20.0})
    coverage = idle.model_copy(
        update={"evolution": idle.evolution.model_copy(update={"fitness": "coverage"})}
    )
    for cfg, sign in ((idle, -1.0), (coverage, 1.0)):
        env = FieldEnv(cfg)
        env.reset(seed=4)
        rewards, done = [], False
        while not done:
            _, reward, _, done, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            rewards.append(reward)
        assert all(sign * r >= 0.0 for r in rewards) and sign * sum(rewards) > 0.0
