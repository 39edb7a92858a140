"""Real areas: GeoJSON outlines and ROS occupancy maps become rectangles and obstacles that
every controller respects; bad files are one line that names the file."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from shapely.geometry import Point, shape

import physfield as pf
from physfield.areas import enu, load_occupancy, merge_rectangles
from physfield.files import FileFormatError

CONTROLLERS = ["physfield", "correlated-walk", "pherphys", "stico", "lawnmower", "coverage-field"]


def geojson(tmp: Path, coordinates: list, kind: str = "Polygon", name: str = "a") -> Path:
    path = tmp / f"{name}.geojson"
    feature = {
        "type": "Feature",
        "properties": {},
        "geometry": {"type": kind, "coordinates": coordinates},
    }
    path.write_text(json.dumps(feature))
    return path


def square(side: float) -> list:
    return [[[0, 0], [side, 0], [side, side], [0, side], [0, 0]]]


def test_a_square_polygon_gives_exactly_the_rectangles_results(tmp_path: Path) -> None:
    path = geojson(tmp_path, square(20.0))
    for kind in pf.config.CONTROLLERS:
        targets = 3 if pf.controllers()[pf.config.CONTROLLERS.index(kind)].needs_targets else 0
        rect = pf.Config.preset("paper-30s").with_overrides(
            {"controller.kind": kind, "targets.count": targets}
        )
        poly = rect.with_overrides({"area.shape": str(path)})
        assert poly.area.file_obstacles == ()
        genome = np.linspace(-1, 1, pf.genome_size(rect)) if kind == "physfield" else None
        a, b = pf.simulate(rect, genome, 3), pf.simulate(poly, genome, 3)
        assert np.array_equal(a.trajectory, b.trajectory, equal_nan=True), kind
        assert a.coverage_m2 == b.coverage_m2


@st.composite
def star_with_hole(draw: st.DrawFn) -> tuple[list, list]:
    """A star-shaped outline about (15, 15) and a small convex hole near its centre."""
    n = draw(st.integers(5, 12))
    radii = draw(st.lists(st.floats(8.0, 14.0), min_size=n, max_size=n))
    outline = [
        [15 + r * math.cos(2 * math.pi * k / n), 15 + r * math.sin(2 * math.pi * k / n)]
        for k, r in enumerate(radii)
    ]
    h = draw(st.floats(1.0, 3.0))
    hole = [[15 - h, 15 - h], [15 - h, 15 + h], [15 + h, 15 + h], [15 + h, 15 - h]]
    return [*outline, outline[0]], [*hole, hole[0]]


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    shape_and_hole=star_with_hole(), seed=st.integers(0, 1000), kind=st.sampled_from(CONTROLLERS)
)
def test_agents_stay_inside_random_polygons_and_out_of_their_holes(
    tmp_path: Path, shape_and_hole: tuple[list, list], seed: int, kind: str
) -> None:
    outline, hole = shape_and_hole
    path = geojson(tmp_path, [outline, hole], name=f"star{seed}")
    cfg = pf.Config.from_dict(
        {"area": {"shape": str(path)}, "episode": {"duration": 20.0}, "controller": {"kind": kind}}
    )
    genome = np.linspace(-2, 2, pf.genome_size(cfg)) if kind == "physfield" else None
    ep = pf.simulate(cfg, genome, seed)
    # The area's frame: the outline's bounding box from the origin.
    x0, y0 = min(p[0] for p in outline), min(p[1] for p in outline)
    region = shape({"type": "Polygon", "coordinates": [outline, hole]})
    from shapely import affinity

    region = affinity.translate(region, -x0, -y0)
    # Soft contacts may press an agent a few cm into a wall; its centre never crosses it.
    inside = region.buffer(0.05)
    points = ep.trajectory.reshape(-1, 2)
    points = points[np.isfinite(points[:, 0])]
    outside = [p for p in points if not inside.contains(Point(p))]
    assert outside == [], f"{kind}, seed {seed}: {len(outside)} samples outside, e.g. {outside[0]}"
    # Coverable area: the polygon's, within one cell's error along its boundary.
    cell = cfg.coverage.cell
    assert abs(ep.coverable_m2 - region.area) <= region.length * cell


def test_lon_lat_outlines_are_projected_to_metres(tmp_path: Path) -> None:
    east, north = enu(np.array([5.001, 5.0]), np.array([52.0, 52.001]), 5.0, 52.0)
    # One millidegree of longitude at 52° N is about 68.7 m; of latitude about 111.3 m.
    assert abs(east[0] - 68.7) < 0.2 and abs(north[1] - 111.3) < 0.2
    cfg = pf.Config.preset("field")
    assert cfg.area.width == pytest.approx(200.0 / 5.0, rel=0.01)
    assert cfg.area.height == pytest.approx(140.0 / 5.0, rel=0.01)


def test_random_obstacles_are_drawn_inside_a_polygon(tmp_path: Path) -> None:
    path = geojson(tmp_path, square(30.0))
    cfg = pf.Config.preset("maps-30s").with_overrides(
        {
            "area.shape": str(
                geojson(
                    tmp_path,
                    [[[0, 0], [30, 0], [30, 12], [14, 12], [14, 25], [0, 25], [0, 0]]],
                    name="l",
                )
            )
        }
    )
    assert path.exists()
    for obstacles in pf.draw_maps(cfg, [1, 2, 3]):
        random = [o for o in obstacles if o.kind != "polygon"]
        assert 1 <= len(random) <= 4
        region = shape(
            {
                "type": "Polygon",
                "coordinates": [[[0, 0], [30, 0], [30, 12], [14, 12], [14, 25], [0, 25], [0, 0]]],
            }
        )
        for o in random:
            assert region.contains(Point(o.center)), o


def occupancy(
    tmp: Path, image: np.ndarray, extra: str = "", name: str = "map", res: float = 0.25
) -> Path:
    Image.fromarray(image).save(tmp / f"{name}.pgm")
    path = tmp / f"{name}.yaml"
    path.write_text(f"image: {name}.pgm\nresolution: {res}\norigin: [1.0, 2.0, 0.0]\n{extra}")
    return path


def test_a_map_of_a_known_world_gives_that_worlds_results(tmp_path: Path) -> None:
    # 20 m × 20 m at 0.25 m (exact in binary), free but for a 4 m × 2 m box at (6, 11).
    image = np.full((80, 80), 254, np.uint8)
    image[80 - 48 : 80 - 40, 16:32] = 0  # rows count from the top: y 10..12, x 4..8
    path = occupancy(tmp_path, image)
    from_map = pf.Config.preset("paper-30s").with_overrides({"area.occupancy": str(path)})
    known = pf.Config.preset("paper-30s").with_overrides(
        {"area.obstacles": [{"kind": "box", "center": [6.0, 11.0], "size": [4.0, 2.0]}]}
    )
    assert [o.model_dump() for o in from_map.area.file_obstacles] == [
        o.model_dump() for o in known.area.obstacles
    ]
    for kind in ("correlated-walk", "lawnmower", "pherphys"):
        a = pf.simulate(from_map.with_overrides({"controller.kind": kind}), None, 5)
        b = pf.simulate(known.with_overrides({"controller.kind": kind}), None, 5)
        assert np.array_equal(a.trajectory, b.trajectory), kind


@pytest.mark.parametrize(
    ("pixel", "negate", "mode", "blocked"),
    [
        (254, 0, "trinary", False),  # white: p = 0.004 < free_thresh
        (0, 0, "trinary", True),  # black: occupied
        (205, 0, "trinary", True),  # grey: p = 0.196…, not below free_thresh: unknown
        (206, 0, "trinary", False),  # p = 0.192 < 0.196: free
        (0, 1, "trinary", False),  # negated: black is free
        (254, 1, "trinary", True),  # negated: white is occupied
        (0, 0, "raw", False),  # raw: the value itself, 0 free
        (100, 0, "raw", True),
    ],
)
def test_thresholds_and_negate_are_read_as_map_server_documents(
    tmp_path: Path, pixel: int, negate: int, mode: str, blocked: bool
) -> None:
    image = np.full((8, 8), 254 if not negate else 0, np.uint8)
    image[4, 4] = pixel
    path = occupancy(tmp_path, image, f"negate: {negate}\nmode: {mode}\n")
    area = load_occupancy(path)
    cell_blocked = any(
        abs(o["center"][0] - 4.5 * 0.25) < o["size"][0] / 2
        and abs(o["center"][1] - 3.5 * 0.25) < o["size"][1] / 2
        for o in area.obstacles
    )
    assert cell_blocked == blocked


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 30), st.integers(1, 30), st.integers(0, 10_000), st.floats(0.0, 1.0))
def test_the_rectangle_merge_covers_exactly_the_blocked_cells(
    rows: int, cols: int, seed: int, density: float
) -> None:
    blocked = np.random.default_rng(seed).random((rows, cols)) < density
    rects = merge_rectangles(blocked)
    cover = np.zeros_like(blocked, dtype=int)
    for c, r, w, h in rects:
        cover[r : r + h, c : c + w] += 1
    assert (cover == blocked).all()  # every blocked cell once, no free cell
    assert len(rects) <= int(blocked.sum())


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True
    )


def bad_files(tmp: Path) -> dict[str, tuple[Path, str, str]]:
    """name: (file, the key it goes in, a word the error must say)."""
    files = {}
    malformed = tmp / "malformed.geojson"
    malformed.write_text('{"type": "Polygon", "coordinates": [[[0, 0], [1, 0]')
    files["malformed GeoJSON"] = (malformed, "shape", "not JSON")
    files["not a polygon"] = (
        geojson(tmp, [1.0, 2.0], kind="Point", name="point"),
        "shape",
        "Point",
    )
    bowtie = [[[0, 0], [10, 10], [10, 0], [0, 10], [0, 0]]]
    files["self-intersecting"] = (geojson(tmp, bowtie, name="bowtie"), "shape", "Self-intersection")
    # PyYAML's own message quotes the line with a caret under the column: one line instead.
    broken = tmp / "broken.yaml"
    broken.write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0\n")
    files["malformed YAML"] = (broken, "occupancy", "not YAML: expected ',' or ']'")
    tabbed = tmp / "tabbed.yaml"
    tabbed.write_text("image: map.pgm\n\tresolution: 0.05\n")
    files["YAML with a tab"] = (tabbed, "occupancy", "at line 2, column 1")
    no_image = tmp / "no_image.yaml"
    no_image.write_text("resolution: 0.05\norigin: [0, 0, 0]\n")
    files["YAML without image"] = (no_image, "occupancy", "'image'")
    missing = tmp / "missing.yaml"
    missing.write_text("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    files["missing image"] = (missing, "occupancy", "does not exist")
    (tmp / "junk.pgm").write_bytes(b"not an image at all")
    junk = tmp / "junk.yaml"
    junk.write_text("image: junk.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    files["unreadable image"] = (junk, "occupancy", "cannot read")
    for value in ("0", ".nan"):
        bad = tmp / f"res_{value.strip('.')}.yaml"
        Image.fromarray(np.full((4, 4), 254, np.uint8)).save(tmp / "ok.pgm")
        bad.write_text(f"image: ok.pgm\nresolution: {value}\norigin: [0, 0, 0]\n")
        files[f"resolution {value}"] = (bad, "occupancy", "resolution")
    return files


def test_every_bad_area_file_is_one_line_naming_it_and_writes_nothing(tmp_path: Path) -> None:
    for name, (path, key, word) in bad_files(tmp_path).items():
        with pytest.raises(FileFormatError) as err:
            pf.Config.from_dict({"area": {key: str(path)}})
        message = str(err.value)
        assert str(path) in message and word in message and "\n" not in message, (name, message)
        out = tmp_path / f"out-{path.stem}"
        result = cli("simulate", "--set", f"area.{key}={json.dumps(str(path))}", "--out", str(out))
        assert result.returncode == 2, (name, result.stderr)
        assert result.stderr.count("\n") == 1 and str(path) in result.stderr, (name, result.stderr)
        assert not out.exists(), name


def test_shipped_areas_run_every_controller_and_save_their_map(tmp_path: Path) -> None:
    for preset in ("office-30s", "field-30s", "search-30s"):
        cfg = pf.Config.preset(preset).with_overrides({"episode.duration": 5.0})
        for kind in CONTROLLERS:
            c = cfg.with_overrides({"controller.kind": kind})
            genome = np.zeros(pf.genome_size(c)) if kind == "physfield" else None
            ep = pf.simulate(c, genome, 1)
            assert 0 < ep.coverage_fraction <= 1, (preset, kind)
        back = pf.Episode.load(ep.save(tmp_path / f"{preset}.npz"))
        assert back.obstacles == ep.obstacles and any(
            o.kind in ("polygon", "box") for o in back.obstacles
        )
        # The TOML names the area file (by its full path), and reads back to the same config.
        (tmp_path / f"{preset}.toml").write_text(cfg.to_toml())
        assert pf.Config.from_toml(tmp_path / f"{preset}.toml") == cfg


def test_the_rl_environments_run_on_a_real_area() -> None:
    pytest.importorskip("gymnasium")
    from physfield.envs import FieldEnv, coverage_v0

    cfg = pf.Config.preset("field-30s").with_overrides({"episode.duration": 4.0})
    env = FieldEnv(config=cfg)
    obs, info = env.reset(seed=1)
    assert obs.shape[1:] == (math.ceil(cfg.area.width), math.ceil(cfg.area.height))
    # The obstacles channel marks the pond and the corner outside the L.
    assert obs[3].sum() > 0
    start, total = info["covered_m2"], 0.0
    for _ in range(2):
        obs, reward, *_, info = env.step(env.action_space.sample())
        total += reward
    # The rewards are the area covered on the real area's coverable cells, step by step.
    assert total > 0 and total == pytest.approx(info["covered_m2"] - start)
    par = coverage_v0.parallel_env(config=cfg)
    par.reset(seed=2)
    _, rewards, *_ = par.step({a: np.zeros(2, np.float32) for a in par.agents})
    assert len(rewards) == cfg.agents.count


def test_the_map_loading_benchmark_reads_its_map_afresh() -> None:
    # `physfield bench` times loading a large occupancy map; here a small one, once.
    from physfield import bench, sections

    seconds = bench.occupancy_load_seconds(side=400, repeats=2)
    assert 0 < seconds < 60
    # The cache was cleared before each read: the last one read the file, not the cache.
    info = sections.read_area_file.cache_info()
    assert (info.hits, info.misses) == (0, 1)


@pytest.mark.parametrize("scale", [0.0, -2.0, float("nan"), 2e4])
def test_a_bad_scale_is_refused_by_name_before_the_file_is_read(scale: float) -> None:
    with pytest.raises(pf.ConfigError, match=r"^config area\.scale: "):
        pf.Config.preset("office").with_overrides({"area.scale": scale})
