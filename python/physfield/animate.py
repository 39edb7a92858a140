"""Animation of an episode: agents moving over the field, covered cells filling in."""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.image import AxesImage
from matplotlib.markers import MarkerStyle
from matplotlib.path import Path as Path_

from physfield.config import Config, Obstacle
from physfield.episode import Episode
from physfield.plot import FIELD_CMAP, draw_area, last_known


def _marker_path(name: str) -> Path_:
    marker = MarkerStyle(name)
    return marker.get_path().transformed(marker.get_transform())


# Working agents are dots; a failed one is a cross where it fell.
MARKERS = {False: _marker_path("o"), True: _marker_path("X")}

__all__ = ["animate", "frame_samples", "render_frame"]


def frame_samples(ep: Episode, fps: int, speed: float) -> np.ndarray:
    """Indices of the recorded samples shown, one per frame: ``speed`` simulated seconds
    per wall second at ``fps`` frames per second, the last sample always included."""
    step = max(1, round(speed / fps / (ep.times[1] - ep.times[0]))) if len(ep.times) > 1 else 1
    samples = np.arange(0, len(ep.times), step)
    return samples if samples[-1] == len(ep.times) - 1 else np.append(samples, len(ep.times) - 1)


def _covered_up_to(ep: Episode) -> np.ndarray:
    """For each cell, the first sample at which an agent centre lay in it (inf if never).

    Replays the recorded positions; with sensor_radius > 0 or between samples the episode's
    own counter (shown as the number) is exact, the picture an approximation.
    """
    c = ep.config.coverage.cell
    nx, ny = ep.visits.shape
    first = np.full((nx, ny), np.inf)
    alive = ~np.isnan(ep.trajectory[..., 0])  # a failed agent senses nothing
    xy = np.nan_to_num(ep.trajectory)
    ix = np.clip((xy[..., 0] / c).astype(int), 0, nx - 1)
    iy = np.clip((xy[..., 1] / c).astype(int), 0, ny - 1)
    for t in range(len(ep.times) - 1, -1, -1):
        first[ix[t][alive[t]], iy[t][alive[t]]] = t
    # Cells covered only between samples (or by a sensor radius) appear at the end.
    first[ep.visits > 0] = np.minimum(first[ep.visits > 0], len(ep.times) - 1)
    first[~ep.coverable] = np.inf
    return first


def _field_image(
    ax: plt.Axes, cfg: Config, generators: np.ndarray, weights: np.ndarray
) -> tuple[AxesImage, Callable[[np.ndarray], np.ndarray]]:
    """The interior weights drawn as an image over the generator grid; ``set_data`` with
    ``grid(weights)`` redraws it."""
    xs, ys = np.unique(generators[:, 0]), np.unique(generators[:, 1])
    s = cfg.field.generator_spacing

    def grid(w: np.ndarray) -> np.ndarray:
        return w.reshape(len(xs), len(ys)).T

    image = ax.imshow(
        grid(weights),
        origin="lower",
        extent=(xs[0] - s / 2, xs[-1] + s / 2, ys[0] - s / 2, ys[-1] + s / 2),
        cmap=FIELD_CMAP,
        vmin=-100,
        vmax=100,
        alpha=0.6,
    )
    return image, grid


def _sensed_rgba(sensed: np.ndarray) -> np.ndarray:
    """The sensed cells (cells_x, cells_y bools) as a translucent grey overlay."""
    nx, ny = sensed.shape
    rgba = np.zeros((ny, nx, 4))
    rgba[sensed.T] = (0.1, 0.1, 0.1, 0.35)
    return rgba


def animate(ep: Episode, out: str | Path, fps: int = 10, speed: float = 10.0) -> tuple[Path, int]:
    """Writes a GIF (or an MP4, when ``out`` ends in .mp4 and ffmpeg is present).

    Returns the path and the number of frames.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    samples = frame_samples(ep, fps, speed)
    field_rows = np.searchsorted(ep.field_times, ep.times[samples], side="right") - 1
    first_covered = _covered_up_to(ep)
    cfg = ep.config
    c = cfg.coverage.cell

    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    # A baseline has no field: a neutral one is drawn under it.
    has_field = len(ep.field_weights) > 0
    first = ep.field_weights[0] if has_field else np.zeros(len(ep.generators))
    field, grid = _field_image(ax, cfg, ep.generators, first)
    nx, ny = ep.visits.shape
    covered = ax.imshow(
        np.zeros((ny, nx, 4)), origin="lower", extent=(0, nx * c, 0, ny * c), zorder=2
    )
    shown, failed = last_known(ep.trajectory)
    agents = ax.scatter(*shown[0].T, c="k", s=40, zorder=4)
    label = ax.text(0.02, 1.02, "", transform=ax.transAxes)
    draw_area(ax, cfg, ep.obstacles)

    def draw(frame: int) -> list[object]:
        t = samples[frame]
        if has_field:
            field.set_data(grid(ep.field_weights[field_rows[frame]]))
        covered.set_data(_sensed_rgba(first_covered <= t))
        agents.set_offsets(shown[t])
        # A failed agent stays where it fell, greyed and crossed.
        agents.set_facecolors(["0.6" if f else "k" for f in failed[t]])
        agents.set_paths([MARKERS[bool(f)] for f in failed[t]])
        label.set_text(f"t = {ep.times[t]:6.1f} s   covered {ep.coverage_curve[t]:5.0f} m²")
        return [field, covered, agents, label]

    animation = FuncAnimation(fig, draw, frames=len(samples), blit=False)
    if out.suffix == ".mp4" and shutil.which("ffmpeg"):
        writer: PillowWriter | FFMpegWriter = FFMpegWriter(fps=fps)
    else:
        out = out.with_suffix(".gif")
        writer = PillowWriter(fps=fps)
    tmp = out.with_name(f".{out.name}.tmp{out.suffix}")
    try:
        animation.save(tmp, writer=writer, dpi=80)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return out, len(samples)


def render_frame(
    cfg: Config,
    generators: np.ndarray,
    weights: np.ndarray | None,
    visits: np.ndarray,
    positions: np.ndarray,
    working: np.ndarray,
    t: float,
    dpi: int = 80,
    obstacles: Sequence[Obstacle] | None = None,
) -> np.ndarray:
    """One frame in the animation's style, as an RGB array (height, width, 3) uint8: the
    field (when ``weights`` is given), the sensed cells, the agents (a failed one crossed)
    and the area with ``obstacles`` (the episode's map). The RL environments' ``render()``."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5), dpi=dpi)
    try:
        if weights is not None:
            _field_image(ax, cfg, generators, weights)
        c = cfg.coverage.cell
        nx, ny = visits.shape
        ax.imshow(_sensed_rgba(visits > 0), origin="lower", extent=(0, nx * c, 0, ny * c), zorder=2)
        failed = ~np.asarray(working, dtype=bool)
        agents = ax.scatter(*positions.T, c=["0.6" if f else "k" for f in failed], s=40, zorder=4)
        agents.set_paths([MARKERS[bool(f)] for f in failed])
        covered = float((visits > 0).sum()) * c * c
        ax.text(
            0.02, 1.02, f"t = {t:6.1f} s   sensed cells {covered:5.0f} m²", transform=ax.transAxes
        )
        draw_area(ax, cfg, obstacles)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]
    finally:
        plt.close(fig)
