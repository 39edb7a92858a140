"""Swarm scale: the split solver against the direct sum, its determinism, its bad input,
the largest configs, the lawnmower's blocks and ``bench --scale``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import physfield as pf
from physfield.scale import force_error, scale_config


def split_cfg(width: float, height: float, **overrides: object) -> pf.Config:
    return pf.Config().with_overrides(
        {"area.width": width, "area.height": height, "field.solver": "split", **overrides}
    )


def relative_error(cfg: pf.Config, agents: np.ndarray, weights: np.ndarray) -> float:
    """max |F_split − F_direct| / rms |F_direct| at ``agents``."""
    want = pf.config_force(cfg.with_overrides({"field.solver": "direct"}), agents, weights)
    got = pf.config_force(cfg, agents, weights)
    rms = np.sqrt(np.mean(np.sum(want**2, axis=1)))
    return float(np.max(np.linalg.norm(got - want, axis=1)) / rms)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    width=st.floats(8.0, 36.0),
    height=st.floats(8.0, 36.0),
    spacing=st.sampled_from([0.5, 1.0, 2.0]),
    seed=st.integers(0, 2**32 - 1),
)
def test_split_is_within_1e_3_of_direct_anywhere_in_and_around_the_area(
    width: float, height: float, spacing: float, seed: int
) -> None:
    radius = max(6.0, 6.0 * spacing)  # the default, and at least six spacings
    if radius > min(width, height):
        return
    cfg = split_cfg(
        width, height, **{"field.generator_spacing": spacing, "field.split_radius": radius}
    )
    rng = np.random.default_rng(seed)
    weights = rng.uniform(-100, 100, cfg.core().generators)
    generators = cfg.core()
    inside = rng.uniform(0, [width, height], (300, 2))
    # On generators, on the walls and corners, just outside the area, and far outside it
    # (where the stencil leaves the far grid and the direct sum answers).
    at_generators = np.array(
        [[(i + 0.5) * spacing, (j + 0.5) * spacing] for i in range(3) for j in range(3)]
    )
    walls = np.array([[0, 0], [width, height], [0, height / 2], [width / 2, 0], [width, 0]])
    outside = np.array([[-0.3, height / 2], [width + 0.4, 1.0], [-50.0, -50.0], [3 * width, 2.0]])
    agents = np.vstack([inside, at_generators, walls, outside]).astype(float)
    assert generators.generators == len(weights)
    assert relative_error(cfg, agents, weights) <= 1e-3


def test_the_error_check_fails_when_the_cutoff_is_too_short() -> None:
    assert force_error(40.0) <= 1e-3
    assert force_error(40.0, radius=2.0) > 1e-3


def test_split_episodes_are_bit_identical_across_threads_tiles_and_batch_positions() -> None:
    cfg = split_cfg(30.0, 30.0, **{"agents.count": 12, "episode.duration": 8.0})
    genomes = np.random.default_rng(2).standard_normal((3, pf.genome_size(cfg)))
    seeds = [5, 1, 4]
    base = pf.evaluate(cfg, genomes, seeds, threads=1, tile=1)
    np.testing.assert_array_equal(pf.evaluate(cfg, genomes, seeds, threads=2, tile=3), base)
    np.testing.assert_array_equal(pf.evaluate(cfg, genomes, seeds, threads=2, tile=1), base)
    # One episode alone equals its place in the batch.
    alone = pf.evaluate(cfg, genomes[2:], [4], threads=1)
    assert alone[0, 0] == base[2, 2]
    a, b = pf.simulate(cfg, genomes[0], seed=1), pf.simulate(cfg, genomes[0], seed=1)
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert a.coverage_m2 == base[0, 1]


def test_the_direct_solver_is_the_default_and_the_pinned_presets_keep_it() -> None:
    assert pf.Config().field.solver == "direct"
    for preset in ("paper", "paper-30s", "coverage", "maps", "office"):
        assert pf.Config.preset(preset).field.solver == "direct", preset
    assert pf.Config.preset("swarm").field.solver == "split"


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"field.split_radius": 25.0}, "field.split_radius"),  # larger than the area
        ({"field.split_radius": 0.5}, "field.split_radius"),  # below one spacing
        ({"field.split_radius": float("nan")}, "field.split_radius"),
        ({"field.split_order": 5}, "field.split_order"),
        ({"field.solver": "fmm"}, "field.solver"),
    ],
)
def test_bad_split_settings_are_refused_by_name(overrides: dict, field: str) -> None:
    with pytest.raises(pf.ConfigError) as err:
        split_cfg(20.0, 20.0, **overrides).core()
    message = str(err.value)
    assert field in message and "\n" not in message, message


def test_a_640_m_config_with_5000_agents_runs_in_linear_memory() -> None:
    cfg = split_cfg(640.0, 640.0, **{"agents.count": 5000, "episode.duration": 0.5})
    ep = pf.simulate(cfg, np.zeros(pf.genome_size(cfg)), seed=0)
    assert ep.trajectory.shape[1:] == (5000, 2)
    assert ep.trajectory.nbytes == len(ep.times) * 5000 * 2 * 8
    assert ep.coverage_m2 > 0


def test_the_lawnmower_cuts_a_large_team_into_blocks_of_equal_area() -> None:
    cfg = pf.Config.preset("swarm").with_overrides(
        {
            "area.width": 40.0,
            "area.height": 30.0,
            "agents.count": 15,
            "controller.kind": "lawnmower",
            "episode.duration": 1.0,
        }
    )
    strips = pf.simulate(cfg.with_overrides({"controller.lawnmower.partition": "strips"}), seed=2)
    blocks = pf.simulate(cfg, seed=2)
    assert not np.array_equal(strips.trajectory, blocks.trajectory)
    # In a long run every block is swept: the team covers the whole area.
    done = pf.simulate(cfg.with_overrides({"episode.duration": 240.0}), seed=2)
    assert done.coverage_m2 == 40.0 * 30.0


def test_bench_scale_writes_its_table_and_figure(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "physfield.cli", "bench", "--scale", "--sides", "20,40"]
    out = subprocess.run(
        [*command, "--repeats", "1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    )
    rows = json.loads((tmp_path / "scale.json").read_text())
    assert [r["side_m"] for r in rows] == [20.0, 40.0] and [r["agents"] for r in rows] == [5, 20]
    assert all(r["force_error"] <= 1e-3 for r in rows)
    assert (tmp_path / "scale.png").stat().st_size > 0
    assert "split/walk" in out.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "bench", "--scale", "--sides", "20,x"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode != 0 and "--sides" in bad.stderr


def test_the_new_keys_leave_older_fingerprints_so_older_runs_resume() -> None:
    # The fingerprints of these presets before the split solver and the blocks existed.
    before = {
        "paper": "be4d3e01da850676",
        "paper-30s": "f003b717d91025a5",
        "coverage-30s": "cc019b5f68b64dad",
        "maps-30s": "a2c921f1470aae72",
    }
    for preset, fingerprint in before.items():
        assert pf.Config.preset(preset).fingerprint() == fingerprint, preset
    cfg = pf.Config.preset("paper-30s")
    assert cfg.with_overrides({"field.solver": "split"}).fingerprint() != before["paper-30s"]
    partition = {"controller.lawnmower.partition": "blocks"}
    assert cfg.with_overrides(partition).fingerprint() != before["paper-30s"]


def test_scale_configs_keep_the_paper_density() -> None:
    for side, agents in ((20.0, 5), (160.0, 320), (320.0, 1280)):
        cfg = scale_config(side, "split")
        assert cfg.agents.count == agents and cfg.area.width == side
