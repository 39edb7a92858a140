"""Floor plans and path distance (docs/maps.md#floor-plans): each seed its own plan, every
room reachable; a field that measures distance along paths; the frontier baseline; the
rooms experiment end to end; bad input refused by name."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest

import physfield as pf


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True, cwd=cwd
    )


def reachable(coverable: np.ndarray) -> bool:
    """Whether every coverable cell joins every other through cells sharing a side."""
    cells = {tuple(c) for c in np.argwhere(coverable)}
    start = next(iter(cells))
    seen, todo = {start}, deque([start])
    while todo:
        x, y = todo.popleft()
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if n in cells and n not in seen:
                seen.add(n)
                todo.append(n)
    return len(seen) == len(cells)


def test_each_seed_draws_its_own_plan_with_every_room_reachable() -> None:
    cfg = pf.Config.preset("rooms")
    assert cfg.field.distance == "path" and cfg.area.random_rooms is not None
    assert {"path_nearest_distance", "path_uncovered"} <= set(cfg.policy.inputs)
    plans = pf.draw_maps(cfg, [1, 2, 3])
    assert plans[0] != plans[1] != plans[2]
    assert pf.draw_maps(cfg, [2]) == plans[1:2], "a seed's plan is its own"
    short = cfg.with_overrides({"episode.duration": 1.0})
    for seed, plan in zip([1, 2, 3], plans, strict=True):
        ep = pf.simulate(short, None, seed=seed)
        assert ep.obstacles == plan
        assert all(o.kind == "box" for o in plan)
        walls = [o for o in plan if min(o.size) == pytest.approx(0.2)]
        assert len(walls) == len(plan)
        assert reachable(ep.coverable)
        # The walls block cells: the plan's coverable area is less than the floor's.
        assert ep.coverable.sum() * 0.04 < 24 * 16 - 5


def test_furniture_keeps_clear_of_the_walls_and_the_doors_open() -> None:
    cfg = pf.Config.preset("rooms").with_overrides(
        {"area.random_obstacles": {"count": [2, 3], "size": [0.6, 1.2], "clearance": 1.0}}
    )
    for seed in range(5):
        plan = pf.draw_maps(cfg, [seed])[0]
        ep = pf.simulate(cfg.with_overrides({"episode.duration": 0.1}), None, seed=seed)
        furniture = [o for o in plan if o.kind == "circle" or min(o.size) > 0.2 + 1e-9]
        assert 2 <= len(furniture) <= 3
        assert reachable(ep.coverable)


def test_path_distance_in_an_empty_area_is_the_straight_line_bit_for_bit() -> None:
    cfg = pf.Config.preset("paper-30s")
    genomes = np.random.default_rng(0).standard_normal((2, pf.genome_size(cfg)))
    path = cfg.with_overrides({"field.distance": "path"})
    np.testing.assert_array_equal(
        pf.evaluate(cfg, genomes, [0, 1, 2]), pf.evaluate(path, genomes, [0, 1, 2])
    )


def test_on_floor_plans_the_path_field_covers_more_than_the_straight_one() -> None:
    cfg = pf.Config.preset("rooms").with_overrides(
        {"controller.kind": "coverage-field", "episode.duration": 90.0}
    )
    seeds = [5, 6, 7]
    path = pf.evaluate(cfg, None, seeds)[0]
    straight = pf.evaluate(cfg.with_overrides({"field.distance": "euclidean"}), None, seeds)[0]
    assert path.mean() > 1.4 * straight.mean(), (path, straight)


def test_frontier_sweeps_floor_plans_faster_than_the_walk() -> None:
    # (In the first minute a fast walker keeps up: frontier's lead grows as rooms empty.)
    cfg = pf.Config.preset("rooms").with_overrides({"episode.duration": 120.0})
    frontier = pf.evaluate(cfg.with_overrides({"controller.kind": "frontier"}), None, [1, 2])
    walk = pf.evaluate(cfg.with_overrides({"controller.kind": "correlated-walk"}), None, [1, 2])
    assert frontier.mean() > 1.3 * walk.mean(), (frontier, walk)


def test_the_lawnmower_gives_up_a_lane_end_beside_a_wall_instead_of_pressing_on_it() -> None:
    # Plan 1000 puts a decomposition lane 2.5 cm from a wall, its end in a corner no agent
    # can reach: two agents used to press against that wall from the first minute to the
    # end (0.83 covered, 11 wall contacts per agent-minute). They now give the lane end up
    # and sweep on.
    cfg = pf.Config.preset("rooms").with_overrides({"controller.kind": "lawnmower"})
    ep = pf.simulate(cfg, None, seed=1000)
    assert ep.obstacle_contacts_per_agent_minute < 2.0
    assert ep.coverage_fraction > 0.9


def test_the_weight_range_bounds_what_the_network_sets() -> None:
    cfg = pf.Config.preset("rooms").with_overrides({"policy.weight_range": [-100.0, 0.0]})
    genome = np.random.default_rng(1).standard_normal(pf.genome_size(cfg)) * 3
    rows = np.random.default_rng(2).uniform(0, 1, (200, len(cfg.policy.inputs)))
    weights = pf.policy_forward(cfg, genome, rows)
    assert weights.min() >= -100 and weights.max() <= 0 and weights.std() > 1
    full = pf.policy_forward(
        cfg.with_overrides({"policy.weight_range": [-100.0, 100.0]}), genome, rows
    )
    np.testing.assert_allclose(weights, -100 + (full + 100) / 2, atol=1e-9)


@pytest.mark.parametrize(
    ("key", "value", "named"),
    [
        ("area.random_rooms.door", 0.3, "area.random_rooms.door: must be in [0.5, 14]"),
        ("area.random_rooms.door", 15.0, "area.random_rooms.door: must be in [0.5, 14]"),
        ("area.random_rooms.wall", 0.001, "area.random_rooms.wall: must be in [0.01, 1]"),
        ("area.random_rooms.rooms", [4, 40], "area.random_rooms.rooms: must be [min, max]"),
        ("area.random_rooms.loops", -0.5, "area.random_rooms.loops: must be in [0, 1]"),
        ("field.distance", "geodesic", "field.distance"),
        ("field.solver", "split", 'field.distance: "path" needs field.solver = "direct"'),
        ("policy.weight_range", [0.0, -100.0], "policy.weight_range: must be [lo, hi]"),
    ],
)
def test_bad_floor_plans_and_distances_are_refused_by_name(
    tmp_path: Path, key: str, value: object, named: str
) -> None:
    with pytest.raises(pf.ConfigError, match=named.replace("[", r"\[").replace("]", r"\]")):
        pf.Config.preset("rooms").with_overrides({key: value})
    out = tmp_path / "ep"
    result = cli(
        "simulate", "--preset", "rooms", "--set", f"{key}={json.dumps(value)}", "--out", str(out)
    )
    assert result.returncode == 2 and result.stderr.count("\n") == 1, result.stderr
    assert key.split(".")[-1] in result.stderr
    assert not out.exists()


def test_the_rooms_experiment_writes_its_table_figure_and_gallery(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    genome = np.random.default_rng(3).standard_normal(pf.genome_size(pf.Config.preset("rooms")))
    np.save(tmp_path / "g.npy", genome)
    out = tmp_path / "rooms"
    result = cli(
        "experiment",
        "rooms",
        "--preset",
        "rooms",
        "--set",
        "episode.duration=6",
        "--genome",
        str(tmp_path / "g.npy"),
        "--seeds",
        "2",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    for name in ("rooms.csv", "rooms.md", "rooms.png", "rooms_gallery.png"):
        assert (out / name).stat().st_size > 0, name
    rows = (out / "rooms.csv").read_text().splitlines()
    # 2 worlds × 2 conditions × 9 controllers × 2 seeds.
    assert len(rows) == 1 + 2 * 2 * 9 * 2
    md = (out / "rooms.md").read_text()
    for label in ("frontier", "coverage-field (path)", "coverage-field (euclidean)", "office"):
        assert label in md
    assert "Evolved field, floor plans, no failures: " in md


def test_the_floor_plan_presets_are_pinned() -> None:
    # Their results change only on purpose, with the reason in docs/maps.md.
    cfg = pf.Config.preset("rooms-30s")
    genomes = np.random.default_rng(5).standard_normal((2, pf.genome_size(cfg)))
    pinned = [[25.24, 37.92, 35.52, 22.48], [28.68, 38.48, 45.24, 25.8]]
    np.testing.assert_allclose(pf.evaluate(cfg, genomes, [0, 1, 2, 3]), pinned, atol=1e-9)
    failing = pf.Config.preset("rooms-failures").with_overrides(
        {"controller.kind": "frontier", "episode.duration": 60.0}
    )
    ep = pf.simulate(failing, None, 3)
    assert ep.coverage_m2 == pytest.approx(146.44, abs=1e-9)
    np.testing.assert_allclose(ep.failure_times[[1, 4]], [50.53333333, 36.71666667], atol=1e-6)
