"""The RL environments: Gymnasium's and PettingZoo's own checkers, determinism across
batches and threads, equivalence with ``simulate``, and refusals of bad actions."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import physfield as pf
from physfield.envs import FieldEnv, FieldVectorEnv, coverage_v0


def short(duration: float = 6.0, **more: object) -> pf.Config:
    return pf.Config.preset("paper").with_overrides({"episode.duration": duration, **more})


def test_field_env_passes_gymnasiums_checker() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any complaint of the checker fails the test
        warnings.filterwarnings("ignore", message=".*alternative render modes.*")
        check_env(FieldEnv(short(), render_mode="rgb_array"), skip_render_check=False)


def test_field_env_is_registered_and_vectorized() -> None:
    env = gym.make("physfield/Field-v0", config=short())
    obs, _ = env.reset(seed=2)
    assert obs.shape == (4, 20, 20) and obs.dtype == np.float32
    assert env.action_space.shape == (400,)
    vec = gym.make_vec(
        "physfield/Field-v0", num_envs=3, vectorization_mode="vector_entry_point", config=short()
    )
    obs, _ = vec.reset(seed=2)
    assert obs.shape == (3, 4, 20, 20)
    np.testing.assert_array_equal(obs[0], env.reset(seed=2)[0])


@pytest.mark.parametrize("preset", ["paper", "rooms-30s"])  # straight lines and paths
def test_field_env_fed_a_genomes_decisions_is_simulate(preset: str) -> None:
    cfg = pf.Config.preset(preset).with_overrides({"episode.duration": 12.0})
    genome = np.random.default_rng(4).standard_normal(pf.genome_size(cfg))
    episode = pf.simulate(cfg, genome, seed=9)
    env = FieldEnv(cfg)
    _, info = env.reset(seed=9)
    start = info["covered_m2"]
    per_decision = round(cfg.policy.field_update_interval / cfg.episode.control_interval)
    rewards, truncated, k = [], False, 0
    while not truncated:
        _, reward, terminated, truncated, info = env.step_weights(env.genome_weights(genome))
        rewards.append(reward)
        k += 1
        assert not terminated
        np.testing.assert_array_equal(env.positions(), episode.trajectory[k * per_decision])
    assert k == 6
    assert info["covered_m2"] == episode.coverage_m2
    assert start + sum(rewards) == pytest.approx(episode.coverage_m2, abs=1e-9)
    if preset != "paper":
        return
    # The observation's coverage channel is the episode's visit grid.
    obs = env._stepper.field_observation()[0]
    np.testing.assert_array_equal(obs[0], (episode.visits > 0).astype(np.float32))


def test_field_batches_are_identical_whatever_the_batch_threads_and_position() -> None:
    cfg = short(8.0)
    actions = np.random.default_rng(0).uniform(-1, 1, (4, 400)).astype(np.float32)

    def run(seeds: list[int], threads: int, tile: int | None) -> tuple[np.ndarray, np.ndarray]:
        env = FieldVectorEnv(len(seeds), cfg, threads=threads, tile=tile)
        env.reset(seed=seeds)
        rewards = []
        for a in actions:
            obs, r, _, _, _ = env.step(np.repeat(a[None], len(seeds), axis=0))
            rewards.append(r)
        return obs, np.array(rewards).T

    alone_obs, alone_rewards = run([17], 1, None)
    for threads, tile in ((1, 1), (2, 2), (2, None)):
        obs, rewards = run([3, 5, 17, 2, 8], threads, tile)
        np.testing.assert_array_equal(obs[2], alone_obs[0])
        np.testing.assert_array_equal(rewards[2], alone_rewards[0])


def test_the_vector_env_resets_on_the_step_after_the_end() -> None:
    env = FieldVectorEnv(2, short(4.0))
    env.reset(seed=1)
    zero = np.zeros((2, 400), dtype=np.float32)
    truncated = [env.step(zero)[3] for _ in range(2)]
    assert truncated[0].tolist() == [False, False] and truncated[1].tolist() == [True, True]
    obs, rewards, terminated, truncated_after, _ = env.step(zero)
    assert rewards.tolist() == [0.0, 0.0] and not truncated_after.any() and not terminated.any()
    assert obs[:, 0].sum() <= 2 * 5  # a fresh start: only the cells under the agents


def test_bad_field_actions_are_refused_by_name() -> None:
    env = FieldEnv(short())
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(400))
    env.reset(seed=0)
    with pytest.raises(pf.InputError, match=r"^action: must have shape \(400,\), got \(3,\)$"):
        env.step(np.zeros(3))
    bad = np.zeros(400)
    bad[7] = np.nan
    with pytest.raises(pf.InputError, match=r"^action: element 7 is NaN"):
        env.step(bad)
    bad[7] = 1.5
    with pytest.raises(pf.InputError, match=r"^action: element 7 is 1.5 \(must be finite, in"):
        env.step(bad)
    for _ in range(3):
        env.step(np.zeros(400))
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(400))


def test_coverage_env_passes_pettingzoos_api_and_seed_tests() -> None:
    parallel_api_test(coverage_v0.parallel_env(config=short()), num_cycles=80)
    parallel_seed_test(lambda: coverage_v0.parallel_env(config=short()))
    failing = short().with_overrides({"agents.failures": 2, "agents.failure_window": [1.0, 3.0]})
    parallel_api_test(coverage_v0.parallel_env(config=failing), num_cycles=80)


def test_failed_agents_leave_the_coverage_env() -> None:
    cfg = short().with_overrides({"agents.failures": 2, "agents.failure_window": [1.0, 2.0]})
    env = coverage_v0.parallel_env(config=cfg)
    env.reset(seed=3)
    terminated: list[str] = []
    for _ in range(25):  # 2.5 s: both failures are due
        _, rewards, terms, _, _ = env.step({a: np.array([0.5, 0.2]) for a in env.agents})
        terminated += [a for a, t in terms.items() if t]
        assert len(set(rewards.values())) == 1  # one shared team reward
    assert len(terminated) == 2 and len(env.agents) == 3
    assert not set(terminated) & set(env.agents)


def test_coverage_batches_are_identical_whatever_the_batch_threads_and_position() -> None:
    cfg = short(2.0)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (20, 5, 2))

    def run(seeds: list[int], threads: int) -> tuple[np.ndarray, np.ndarray]:
        b = coverage_v0.batch(len(seeds), config=cfg, threads=threads)
        starts.append(b.reset(seed=seeds))
        rewards = []
        for a in actions:
            obs, r, _, done = b.step(np.repeat(a[None], len(seeds), axis=0))
            rewards.append(r)
        assert done
        return obs, np.array(rewards).T

    starts: list[np.ndarray] = []
    alone_obs, alone_rewards = run([40], 1)
    obs, rewards = run([1, 40, 7], 2)
    # Bit for bit (a resting agent's velocity is +0 wherever its arena lies in the world).
    bits = np.testing.assert_array_equal
    bits(starts[1][1].view(np.uint32), starts[0][0].view(np.uint32))
    bits(obs[1].view(np.uint32), alone_obs[0].view(np.uint32))
    bits(rewards[1].view(np.uint64), alone_rewards[0].view(np.uint64))
    assert obs.shape == (3, 5, 4 + 49 + 12) and obs.dtype == np.float32
    assert (np.abs(obs) <= 1).all()


def test_coverage_observations_mean_what_they_say() -> None:
    cfg = short().with_overrides(
        {"agents.count": 2, "agents.start_positions": [[3.5, 4.5], [10.5, 4.5]]}
    )
    b = coverage_v0.batch(1, config=cfg, neighbours=1, patch=3)
    obs = b.reset(seed=0)[0]
    assert obs.shape == (2, 4 + 9 + 3)
    np.testing.assert_allclose(obs[0, :4], [3.5 / 20, 4.5 / 20, 0, 0])
    # The agent's own cell is sensed (centre of the patch), its neighbours not yet.
    assert obs[0, 4 + 4] == 1 and obs[0, 4:13].sum() == 1
    # Its teammate is 7 m to the right: the offset over the diagonal, then present.
    np.testing.assert_allclose(obs[0, 13:], [7 / np.hypot(20, 20), 0, 1], rtol=1e-6)


def test_bad_agent_actions_are_refused_by_name() -> None:
    b = coverage_v0.batch(2, config=short(1.0))
    with pytest.raises(gym.error.ResetNeeded):
        b.step(np.zeros((2, 5, 2)))
    b.reset(seed=0)
    with pytest.raises(pf.InputError, match=r"^actions: must have shape \(2, 5, 2\)"):
        b.step(np.zeros((2, 5)))
    with pytest.raises(pf.InputError, match=r"^actions: element 3 is inf"):
        b.step(np.where(np.arange(20).reshape(2, 5, 2) == 3, np.inf, 0.0))
    env = coverage_v0.parallel_env(config=short(1.0))
    env.reset(seed=0)
    with pytest.raises(pf.InputError, match=r"^actions: no action for \['agent_4'\]"):
        env.step({f"agent_{i}": np.zeros(2) for i in range(4)})
    with pytest.raises(pf.InputError, match=r"^actions\['agent_0'\]: must have shape \(2,\)"):
        env.step({a: np.zeros(3) for a in env.agents})


def test_render_returns_the_animation_frame() -> None:
    env = FieldEnv(short(), render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.ndim == 3
    assert frame.shape[2] == 3 and frame.std() > 10  # not blank
    pz = coverage_v0.parallel_env(config=short(), render_mode="rgb_array")
    pz.reset(seed=0)
    assert pz.render().shape == frame.shape  # type: ignore[union-attr]


def test_the_ppo_example_trains_and_scores(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")  # the ppo extra, which `make test` installs
    example = Path(__file__).resolve().parent.parent / "examples" / "ppo_field.py"
    result = subprocess.run(
        # Two rollouts of 2 × 60 decisions: a budget in decisions, whatever the load.
        [sys.executable, str(example), "--decisions", "240", "--envs", "2", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["decisions"] == 240 and len(summary["test_seeds"]) == 20
    assert set(summary["scores"]) == {
        "ppo (deterministic)",
        "ppo (sampled)",
        "uniform random actions",
    }
    rows = (tmp_path / "learning_curve.csv").read_text().splitlines()
    assert rows[0] == "decisions,wall_seconds,mean_return_m2"
    assert [int(r.split(",")[0]) for r in rows[1:]] == [120, 240], "a row per rollout"
