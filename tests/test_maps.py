"""Random maps: one per episode seed, redrawn until reachable, refused by name when they
cannot be drawn, recorded by the episode, seen by the RL environments, and the maps
experiment."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import physfield as pf
from physfield import _core
from physfield.cli import cli

FIXED = {"kind": "box", "center": [10.0, 10.0], "size": [2.0, 2.0]}


def maps_config(**overrides: object) -> pf.Config:
    return pf.Config.preset("maps-30s").with_overrides({"episode.duration": 4.0, **overrides})


def test_the_seed_is_the_map() -> None:
    cfg = maps_config()
    a, b, other = (pf.simulate(cfg, None, seed) for seed in (5, 5, 6))
    assert a.obstacles == b.obstacles
    assert a.obstacles != other.obstacles
    assert not np.array_equal(a.coverable, other.coverable)
    # The coverable cells are those of the episode's own obstacles.
    assert a.coverable.sum() < 400


def test_fixed_obstacles_come_first_and_stay() -> None:
    cfg = maps_config(**{"area.obstacles": [FIXED]})
    for seed in range(5):
        ep = pf.simulate(cfg, None, seed)
        assert ep.obstacles[0] == cfg.area.obstacles[0]
        assert 2 <= len(ep.obstacles) <= 5


def test_tiles_keep_each_episode_on_its_own_map() -> None:
    cfg = maps_config()
    genomes = np.random.default_rng(1).standard_normal((2, pf.genome_size(cfg)))
    seeds = np.arange(12, dtype=np.uint64)
    alone = np.array([[pf.simulate(cfg, g, int(s)).coverage_m2 for s in seeds] for g in genomes])
    for tile in (1, 5, 12):
        assert np.array_equal(pf.evaluate(cfg, genomes, seeds, tile=tile), alone), tile


@pytest.mark.parametrize(
    ("random_obstacles", "named"),
    [
        ({"kinds": []}, r"area\.random_obstacles\.kinds"),
        ({"count": [3, 2]}, r"area\.random_obstacles\.count: must be \[min, max\]"),
        ({"size": [4.0, 2.0]}, r"area\.random_obstacles\.size\[1\]"),
        ({"size": [19.0, 19.5]}, r"area\.random_obstacles\.size\[0\]: an obstacle of 19 m"),
        ({"count": [40, 40], "size": [3.0, 3.0]}, r"area\.random_obstacles\.count: 40 obstacles"),
    ],
)
def test_impossible_maps_are_refused_by_name(random_obstacles: dict, named: str) -> None:
    with pytest.raises(pf.ConfigError, match=named):
        maps_config(**{"area.random_obstacles": random_obstacles})


def test_a_map_that_cannot_be_drawn_is_named_when_the_episode_starts() -> None:
    cfg = maps_config(**{"area.random_obstacles": {"count": [20, 20], "size": [3.0, 3.0]}})
    with pytest.raises(pf.ConfigError, match=r"area\.random_obstacles: no map of 20 to 20"):
        pf.simulate(cfg, None, 0)


def test_the_episode_file_keeps_its_map(tmp_path: Path) -> None:
    ep = pf.simulate(maps_config(), None, 3)
    back = pf.Episode.load(ep.save(tmp_path / "ep.npz"))
    assert back.obstacles == ep.obstacles
    assert np.array_equal(back.coverable, ep.coverable)


def test_the_rl_obstacle_channel_is_each_episodes_map() -> None:
    cfg = maps_config()
    seeds = np.array([11, 12], dtype=np.uint64)
    stepper = _core.Stepper(cfg.core(), "field", seeds)
    obs = np.asarray(stepper.field_observation()).reshape(2, 4, 20, 20)
    for i, seed in enumerate(seeds):
        ep = pf.simulate(cfg, None, int(seed))
        assert np.array_equal(obs[i, 3] == 1.0, ~ep.coverable)
        assert [json.dumps(o) for o in json.loads(stepper.obstacles()[i])] == [
            json.dumps(o.model_dump(mode="json")) for o in ep.obstacles
        ]


def test_experiment_maps_reports_held_out_maps(tmp_path: Path) -> None:
    run = tmp_path / "run"
    evolve = CliRunner().invoke(
        cli,
        [
            "evolve",
            "--preset",
            "maps-30s",
            "--set",
            "episode.duration=4",
            "--population",
            "4",
            "--generations",
            "2",
            "--episodes",
            "2",
            "--test-seeds",
            "2",
            "--out",
            str(run),
            "--quiet",
        ],
    )
    assert evolve.exit_code == 0, evolve.output
    out = tmp_path / "maps"
    args = ["experiment", "maps", "--genome", str(run), "--seeds", "3", "--out", str(out)]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    md = (out / "maps.md").read_text()
    assert "| evolved field |" in md and "| lawnmower (replan) |" in md
    assert "Generalization gap of the evolved field" in md and "3 of its training maps" in md
    assert (out / "maps_gallery.png").stat().st_size > 0
    rows = (out / "maps.csv").read_text().splitlines()
    # 7 controllers, 2 conditions, 3 maps; each row names its map's obstacle count.
    assert len(rows) == 1 + 7 * 2 * 3
    assert all(1 <= int(r.split(",")[3]) <= 4 for r in rows[1:])
    # A config without random obstacles is refused in one line.
    plain = CliRunner().invoke(cli, [*args[:4], "--preset", "coverage-30s", "--out", str(out)])
    assert plain.exit_code != 0 and "needs random maps" in plain.output
