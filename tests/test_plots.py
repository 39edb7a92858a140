"""Figures and animation: valid, non-blank PNGs whose plotted data match the episode."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import physfield as pf

pytest.importorskip("matplotlib")
from PIL import Image

from physfield import plot
from physfield.animate import animate, frame_samples
from physfield.figures import episode_figures, run_figures


@pytest.fixture(scope="module")
def episode() -> pf.Episode:
    cfg = pf.Config.preset("paper").with_overrides(
        {
            "episode.duration": 12.0,
            "area.obstacles": [{"kind": "circle", "center": [10, 10], "radius": 2}],
        }
    )
    return pf.simulate(cfg, np.random.default_rng(0).standard_normal(19), seed=1)


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """The figures handed to plot.save, kept open for inspection."""
    figures: list[object] = []
    original = plot.save

    def keep(fig, path):  # type: ignore[no-untyped-def]
        figures.append(fig)
        original(fig, path)
        return path.with_suffix(".png")

    monkeypatch.setattr(plot, "save", keep)
    return figures


def check_png(path: Path, size: tuple[int, int] | None = None) -> None:
    assert path.exists() and path.with_suffix(".svg").exists()
    with Image.open(path) as image:
        assert image.format == "PNG"
        if size:
            assert image.size == size
        pixels = np.asarray(image.convert("L"), dtype=float)
    assert pixels.std() > 10, f"{path} looks blank"


def test_heatmap_shows_the_covered_cells(episode: pf.Episode, tmp_path: Path, captured) -> None:  # type: ignore[no-untyped-def]
    png = plot.coverage_heatmap(episode, tmp_path / "heat")
    check_png(png, (600, 500))
    data = captured[0].axes[0].images[0].get_array()
    covered_cells = int((~np.ma.getmaskarray(data)).sum())
    assert covered_cells * episode.config.coverage.cell**2 == episode.coverage_m2
    assert f"{episode.coverage_m2:.0f} m²" in captured[0].axes[0].get_title()


def test_trajectories_are_the_episode_paths(episode: pf.Episode, tmp_path: Path, captured) -> None:  # type: ignore[no-untyped-def]
    check_png(plot.trajectories(episode, tmp_path / "traj"), (600, 500))
    ax = captured[0].axes[0]
    paths = [line.get_xydata() for line in ax.lines if len(line.get_xydata()) > 1]
    assert len(paths) == 5
    for a, path in enumerate(paths):
        np.testing.assert_array_equal(path, episode.trajectory[:, a])
    final = ax.images[0].get_array()
    np.testing.assert_array_equal(np.asarray(final).T.ravel(), episode.field_weights[-1])


def test_field_snapshots_show_first_and_last_field(
    episode: pf.Episode, tmp_path: Path, captured
) -> None:  # type: ignore[no-untyped-def]
    check_png(plot.field_snapshots(episode, tmp_path / "field"))
    axes = [ax for ax in captured[0].axes if ax.images]
    first = np.asarray(axes[0].images[0].get_array()).T.ravel()
    last = np.asarray(axes[-1].images[0].get_array()).T.ravel()
    np.testing.assert_array_equal(first, episode.field_weights[0])
    np.testing.assert_array_equal(last, episode.field_weights[-1])


def test_weight_response_is_the_network(episode: pf.Episode, tmp_path: Path, captured) -> None:  # type: ignore[no-untyped-def]
    check_png(plot.weight_response(episode.config, episode.genome, tmp_path / "resp"), (600, 400))
    line = captured[0].axes[0].lines[0]
    d, w = line.get_xdata(), line.get_ydata()
    inputs = np.column_stack([d, np.zeros_like(d), np.full_like(d, 0.5), np.full_like(d, 0.5)])
    np.testing.assert_array_equal(w, pf.policy_forward(episode.config, episode.genome, inputs))


def test_coverage_over_time_bands(episode: pf.Episode, tmp_path: Path, captured) -> None:  # type: ignore[no-untyped-def]
    curves = np.array([episode.coverage_curve, episode.coverage_curve * 0.5])
    check_png(plot.coverage_over_time({"a": (episode.times, curves)}, tmp_path / "cov"))
    np.testing.assert_allclose(captured[0].axes[0].lines[0].get_ydata(), curves.mean(axis=0))


def test_run_figures_and_learning_curve(tmp_path: Path, captured) -> None:  # type: ignore[no-untyped-def]
    from physfield.evolve import evolve

    cfg = pf.Config.preset("paper-30s").with_overrides(
        {
            "episode.duration": 4.0,
            "evolution.population": 4,
            "evolution.generations": 3,
            "evolution.test_seeds": 2,
        }
    )
    evolve(cfg, tmp_path / "run")
    files = run_figures([tmp_path / "run"], tmp_path / "figs")
    assert {f.stem for f in files} >= {"learning_curve", "best_heatmap", "coverage_over_time"}
    for f in files:
        check_png(f)
    mean_line = captured[0].axes[0].lines[0]
    np.testing.assert_array_equal(mean_line.get_xdata(), [1, 2, 3])
    # Any generation's best genome can be drawn.
    files = run_figures([tmp_path / "run"], tmp_path / "gen", generations=[1])
    assert "generation1_response" in {f.stem for f in files}


def test_episode_figures_from_a_saved_episode(episode: pf.Episode, tmp_path: Path) -> None:
    loaded = pf.Episode.load(episode.save(tmp_path / "episode.npz"))
    files = episode_figures(loaded, tmp_path / "figures")
    assert len(files) == 4
    for f in files:
        check_png(f)


def test_animation_has_the_expected_frames(episode: pf.Episode, tmp_path: Path) -> None:
    path, frames = animate(episode, tmp_path / "ep.gif", fps=10, speed=4.0)
    # 12 s at 4 simulated seconds per second and 10 fps: a frame per 0.4 s, 31 frames.
    assert frames == len(frame_samples(episode, 10, 4.0)) == 31
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == frames


def test_a_baseline_on_a_real_area_animates(tmp_path: Path) -> None:
    # The lawnmower has no field to draw under it; the office map is all boxes.
    cfg = pf.Config.preset("office-30s").with_overrides(
        {"controller.kind": "lawnmower", "episode.duration": 3.0}
    )
    ep = pf.simulate(cfg, None, 2)
    assert len(ep.field_weights) == 0
    path, frames = animate(ep, tmp_path / "office.gif", fps=5, speed=3.0)
    with Image.open(path) as gif:
        assert gif.n_frames == frames == len(frame_samples(ep, 5, 3.0))


def test_shapes_experiment_writes_its_table(tmp_path: Path) -> None:
    pytest.importorskip("torch")
    from physfield.experiments.shapes import SHAPES, run_shapes

    cfg = pf.Config.preset("paper").with_overrides({"episode.duration": 4.0})
    results = run_shapes(cfg, seeds=3, out=tmp_path)
    assert set(results) == {*SHAPES, "static field"}
    table = (tmp_path / "shapes.md").read_text()
    for name in SHAPES:
        assert f"| {name} |" in table
    rows = (tmp_path / "shapes.csv").read_text().splitlines()
    assert len(rows) == len(SHAPES) + 2 and "nan" not in rows[1].split(",")[2]
    check_png(tmp_path / "shapes.png")
    # The fitted decreasing shape really decreases with distance.
    genome = results["decreasing"]["genome"]
    d = np.linspace(0, 0.8, 9)
    inputs = np.column_stack([d, np.zeros(9), np.full(9, 0.5), np.full(9, 0.5)])
    assert np.all(np.diff(pf.policy_forward(cfg, genome, inputs)) < 0)


def test_failed_agents_are_drawn_where_they_fell(tmp_path: Path, captured) -> None:  # type: ignore[no-untyped-def]
    cfg = pf.Config.preset("coverage-failures").with_overrides(
        {"episode.duration": 30.0, "agents.failure_window": [5.0, 10.0]}
    )
    ep = pf.simulate(cfg, np.zeros(pf.genome_size(cfg)), seed=1)
    check_png(plot.trajectories(ep, tmp_path / "traj"))
    ax = captured[0].axes[0]
    crosses = [line for line in ax.lines if line.get_marker() == "X"]
    assert len(crosses) == 2
    filled, failed = plot.last_known(ep.trajectory)
    for line in crosses:
        x, y = line.get_xdata()[0], line.get_ydata()[0]
        assert any(np.allclose(filled[-1, a], (x, y)) for a in np.flatnonzero(failed[-1]))
    assert "failed at" in ax.get_legend().get_texts()[0].get_text()
    # Plot and animate accept the directory `physfield simulate --out` writes.
    ep.save(tmp_path / "sim" / "episode.npz")
    from physfield.animate import animate

    path, frames = animate(pf.Episode.load(tmp_path / "sim"), tmp_path / "a.gif", speed=30)
    assert path.exists() and frames == 11


def test_a_long_seed_is_shortened_in_a_figure_title_and_a_short_one_kept() -> None:
    from physfield.plot import seed_text

    assert seed_text(12204779488828829237) == "1220…9237"
    assert seed_text(3) == "3" and seed_text(12345678) == "12345678"
