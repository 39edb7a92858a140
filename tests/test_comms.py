"""Local comms (docs/comms.md): the presets, the equivalence with global comms when every
message reaches everyone at once, determinism of lost messages, the comms figures of an
episode, the RL environments on beliefs, refusals by name, and the comms experiment."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.envs import FieldEnv, coverage_v0

CONTROLLERS = ["physfield", "coverage-field", "pherphys", "stico", "lawnmower", "correlated-walk"]


def local(base: str = "coverage-30s", **more: object) -> pf.Config:
    return pf.Config.preset(base).with_overrides(
        {"episode.duration": 15.0, "comms.mode": "local", **more}
    )


def test_the_local_presets_are_the_coverage_world_with_short_lossy_radios() -> None:
    for name, base in [("local", "coverage"), ("local-30s", "coverage-30s")]:
        cfg = pf.Config.preset(name)
        c = cfg.comms
        assert (c.mode, c.range, c.interval, c.loss) == ("local", 5.0, 1.0, 0.2)
        assert cfg.with_overrides({"comms.mode": "global"}) == pf.Config.preset(base)
    assert pf.Config.preset("local-failures").agents.failures == 2
    # A config that says nothing of comms is global, and keeps its fingerprint.
    assert pf.Config.preset("coverage").comms.mode == "global"


def test_the_local_presets_are_pinned() -> None:
    # Their results change only on purpose, with the reason in docs/comms.md.
    cfg = pf.Config.preset("local-30s")
    genomes = np.random.default_rng(5).standard_normal((2, pf.genome_size(cfg)))
    pinned = [[83, 114, 87, 82], [18, 22, 16, 15]]
    np.testing.assert_array_equal(pf.evaluate(cfg, genomes, [0, 1, 2, 3]), pinned)
    failing = pf.Config.preset("local-failures").with_overrides({"controller.kind": "pherphys"})
    ep = pf.simulate(failing, None, 3)
    assert (ep.coverage_m2, ep.comms["messages"], ep.comms["message_bytes"]) == (272, 448, 1877462)


@pytest.mark.parametrize("kind", CONTROLLERS)
def test_local_comms_reaching_everyone_every_step_fly_the_global_episode(kind: str) -> None:
    glob = local(**{"comms.mode": "global", "controller.kind": kind})
    everyone = local(
        **{"comms.range": 1e6, "comms.loss": 0.0, "comms.interval": 0.1, "controller.kind": kind}
    )
    genome = np.linspace(-1, 1, pf.genome_size(glob)) if kind == "physfield" else None
    a, b = pf.simulate(glob, genome, seed=3), pf.simulate(everyone, genome, seed=3)
    np.testing.assert_array_equal(a.trajectory.view(np.uint64), b.trajectory.view(np.uint64))
    np.testing.assert_array_equal(a.visits, b.visits)
    assert a.coverage_m2 == b.coverage_m2
    assert a.comms["messages"] == 0 and b.comms["messages"] == 5 * 150
    assert b.comms["stale_redundant_m2"] == 0.0


def test_lost_messages_are_the_seeds_whatever_the_threads_tile_or_batch_position() -> None:
    cfg = local(**{"comms.loss": 0.4})
    genomes = np.random.default_rng(2).normal(size=(3, pf.genome_size(cfg)))
    seeds = [5, 9, 11, 12]
    one = pf.evaluate(cfg, genomes, seeds, threads=1, tile=1)
    many = pf.evaluate(cfg, genomes, seeds, threads=2, tile=4)
    np.testing.assert_array_equal(one.view(np.uint64), many.view(np.uint64))
    alone = pf.evaluate(cfg, genomes[1:2], [11], threads=1)
    assert alone[0, 0] == one[1, 2]
    # The loss is drawn: another loss, another episode; the same config, the same one.
    lossless = pf.evaluate(cfg.with_overrides({"comms.loss": 0.0}), genomes, seeds)
    assert not np.array_equal(lossless, one)


def test_an_episodes_comms_figures_follow_range_and_loss() -> None:
    cfg = local(**{"controller.kind": "coverage-field"})
    near = pf.simulate(cfg.with_overrides({"comms.range": 2.0, "comms.loss": 0.7}), seed=1)
    far = pf.simulate(cfg.with_overrides({"comms.range": 1e6, "comms.loss": 0.0}), seed=1)
    # One broadcast per agent per second; everyone hears everyone without loss.
    assert near.comms["messages"] == far.comms["messages"] == 5 * 15
    assert far.comms["messages_delivered"] == 4 * far.comms["messages"]
    assert near.comms["messages_delivered"] < far.comms["messages_delivered"] / 4
    assert near.comms["belief_known"] < far.comms["belief_known"]
    assert near.comms["stale_redundant_m2"] >= far.comms["stale_redundant_m2"]
    assert far.comms["message_bytes"] > 8 * far.comms["messages"]
    # The figures travel with the episode's file, and into compare's metrics.
    assert near.metrics()["messages"] == 75.0


def test_comms_figures_survive_the_episode_file(tmp_path: Path) -> None:
    ep = pf.simulate(local(), seed=2)
    back = pf.Episode.load(ep.save(tmp_path / "ep.npz"))
    assert back.comms == ep.comms and back.comms["messages"] > 0


def test_bad_comms_values_are_refused_by_name() -> None:
    for key, value, pattern in [
        ("comms.range", -1.0, r"comms\.range: must be in \[0, 1000000\]"),
        ("comms.loss", 1.5, r"comms\.loss: must be in \[0, 1\]"),
        ("comms.loss", -0.1, r"comms\.loss"),
        ("comms.interval", 0.05, r"comms\.interval: must be in \[0\.1, 1000\]"),
        ("comms.mode", "radio", r"comms\.mode"),
    ]:
        with pytest.raises(pf.ConfigError, match=pattern):
            local(**{key: value})


def test_the_field_env_runs_with_local_comms() -> None:
    env = FieldEnv(local(**{"episode.duration": 6.0}))
    env.reset(seed=0)
    for _ in range(3):
        _, reward, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        assert np.isfinite(reward)


def test_each_agents_patch_in_coverage_v0_is_its_own_belief() -> None:
    # Two agents 3 m apart, at rest: each patch (7 × 7) reaches the other's start cell.
    starts = {"agents.count": 2, "agents.start_positions": [[3.5, 4.5], [6.5, 4.5]]}
    cfg = pf.Config.preset("paper").with_overrides({"episode.duration": 3.0, **starts})

    def covered_in_patch(c: pf.Config) -> float:
        b = coverage_v0.batch(1, config=c, neighbours=1, patch=7)
        b.reset(seed=0)
        obs, *_ = b.step(np.zeros((1, 2, 2)))
        return float((obs[0, 0, 4 : 4 + 49] == 1).sum())

    deaf = {"comms.mode": "local", "comms.range": 0.0, "comms.interval": 0.1}
    assert covered_in_patch(cfg) == 2
    assert covered_in_patch(cfg.with_overrides(deaf)) == 1
    heard = {**deaf, "comms.range": 10.0, "comms.loss": 0.0}
    assert covered_in_patch(cfg.with_overrides(heard)) == 2


def test_the_comms_experiment_writes_its_table_and_figure(tmp_path: Path) -> None:
    genome = tmp_path / "genome.npy"
    cfg = pf.Config.preset("local-30s")
    np.save(genome, np.linspace(-1, 1, pf.genome_size(cfg)))
    out = tmp_path / "comms"
    cmd = [sys.executable, "-m", "physfield.cli", "experiment", "comms", "--preset", "local-30s"]
    cmd += ["--genome", str(genome), "--seeds", "2", "--out", str(out)]
    cmd += ["--set", "episode.duration=3"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    rows = (out / "comms.csv").read_text().splitlines()
    # 2 conditions × 17 settings (global, 5 ranges × 3 losses, the preset's own) × 6
    # controllers × 2 seeds, and the header.
    assert len(rows) == 1 + 2 * 17 * 6 * 2
    md = (out / "comms.md").read_text()
    assert "at 5 m, loss 0.2" in md and "beats the walk" in md
    assert (out / "comms.png").stat().st_size > 10_000
