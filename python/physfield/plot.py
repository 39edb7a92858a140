"""Figures of runs and episodes (``pip install physfield[plot]``), headless (Agg).

Every function draws one figure, writes it as PNG and SVG, and returns the PNG's path.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Patch, Rectangle
from matplotlib.patches import Polygon as MplPolygon

from physfield.config import Config, Obstacle
from physfield.episode import Episode, atomic_write
from physfield.simulation import policy_forward
from physfield.stats import t_critical_95

__all__ = [
    "FIELD_CMAP",
    "comms_figure",
    "coverage_heatmap",
    "coverage_over_time",
    "draw_area",
    "field_snapshots",
    "learning_curve",
    "map_gallery",
    "save",
    "trajectories",
    "weight_response",
]

DPI = 100
FIELD_CMAP = "RdBu_r"  # red repels (positive weight), blue attracts


def save(fig: Figure, path: Path) -> Path:
    """Writes ``path`` with suffixes .png and .svg atomically, and closes the figure."""
    png = path.with_suffix(".png")
    for target, fmt in ((png, "png"), (path.with_suffix(".svg"), "svg")):
        atomic_write(target, lambda f, fmt=fmt: fig.savefig(f, format=fmt, dpi=DPI))
    plt.close(fig)
    return png


def draw_area(ax: plt.Axes, cfg: Config, obstacles: Sequence[Obstacle] | None = None) -> None:
    """Area outline and obstacles (an episode's map; the config's fixed ones if not given),
    in metres."""
    ax.add_patch(Rectangle((0, 0), cfg.area.width, cfg.area.height, fill=False, lw=1.5))
    fixed = (*cfg.area.file_obstacles, *cfg.area.obstacles)
    for o in fixed if obstacles is None else obstacles:
        if o.kind == "box":
            corner = (o.center[0] - o.size[0] / 2, o.center[1] - o.size[1] / 2)
            patch: Patch = Rectangle(corner, o.size[0], o.size[1], color="0.3", zorder=3)
        elif o.kind == "circle":
            patch = Circle(o.center, o.radius, color="0.3", zorder=3)
        else:
            patch = MplPolygon(o.points, closed=True, color="0.3", zorder=3)
        ax.add_patch(patch)
    ax.set_xlim(-0.6, cfg.area.width + 0.6)
    ax.set_ylim(-0.6, cfg.area.height + 0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _field_image(ax: plt.Axes, ep: Episode, row: int) -> matplotlib.image.AxesImage:
    """Interior generator weights of one field row, as the grid they form."""
    xs, ys = np.unique(ep.generators[:, 0]), np.unique(ep.generators[:, 1])
    grid = ep.field_weights[row].reshape(len(xs), len(ys)).T
    s = ep.config.field.generator_spacing
    extent = (xs[0] - s / 2, xs[-1] + s / 2, ys[0] - s / 2, ys[-1] + s / 2)
    return ax.imshow(
        grid, origin="lower", extent=extent, cmap=FIELD_CMAP, vmin=-100, vmax=100, alpha=0.85
    )


def seed_text(seed: int) -> str:
    """A seed as a figure shows it: whole when short, else its first and last digits (a
    stream's seeds are 20-digit numbers; the files hold them whole)."""
    text = str(seed)
    return text if len(text) <= 8 else f"{text[:4]}…{text[-4:]}"


def coverage_heatmap(ep: Episode, path: Path, seed_label: str | None = None) -> Path:
    """Visits per cell, obstacle cells greyed, coverage in the title (on two lines, so that
    it fits the figure)."""
    cfg = ep.config
    fig, ax = plt.subplots(figsize=(6, 5))
    visits = np.ma.masked_where(~ep.coverable | (ep.visits == 0), ep.visits).T
    c = cfg.coverage.cell
    extent = (0, ep.visits.shape[0] * c, 0, ep.visits.shape[1] * c)
    image = ax.imshow(visits, origin="lower", extent=extent, cmap="viridis", vmin=1)
    fig.colorbar(image, ax=ax, label="visits")
    draw_area(ax, cfg, ep.obstacles)
    ax.set_title(
        f"coverage {ep.coverage_m2:.0f} m² ({100 * ep.coverage_fraction:.1f}%) "
        f"in {cfg.episode.duration:g} s\n{seed_label or 'seed ' + seed_text(ep.seed)}",
        fontsize=11,
    )
    return save(fig, path)


def map_gallery(
    episodes: Sequence[Episode], path: Path, titles: Sequence[str] | None = None
) -> Path:
    """One panel per episode: its map, the cells its team covered, and every agent's path;
    each titled with ``titles`` (or its seed) and its coverage."""
    cols = min(3, len(episodes))
    rows = -(-len(episodes) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.6 * rows), squeeze=False)
    names = titles or [f"seed {ep.seed}" for ep in episodes]
    for ax, ep, name in zip(axes.flat, episodes, names, strict=False):
        c = ep.config.coverage.cell
        nx, ny = ep.visits.shape
        covered = np.ma.masked_where(~ep.coverable | (ep.visits == 0), ep.visits > 0).T
        ax.imshow(
            covered,
            origin="lower",
            extent=(0, nx * c, 0, ny * c),
            cmap="Greens",
            vmin=0,
            vmax=1.6,
            alpha=0.6,
        )
        for a in range(ep.trajectory.shape[1]):
            ax.plot(*ep.trajectory[:, a].T, lw=0.8)
        draw_area(ax, ep.config, ep.obstacles)
        ax.set_title(f"{name}: {100 * ep.coverage_fraction:.1f}% covered", fontsize=9)
        ax.set_xlabel("")
        ax.set_ylabel("")
    for ax in list(axes.flat)[len(episodes) :]:
        ax.set_axis_off()
    fig.tight_layout()
    return save(fig, path)


def last_known(trajectory: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The trajectory with each failed agent held where it failed (NaN rows filled with
    its last position), and a (T, agents) mask of the samples after its failure."""
    failed = np.isnan(trajectory[..., 0])
    filled = trajectory.copy()
    for t in range(1, len(filled)):
        filled[t][failed[t]] = filled[t - 1][failed[t]]
    return filled, failed


def trajectories(ep: Episode, path: Path) -> Path:
    """Every agent's path over the final field weights; start ○, end ×; an agent that
    failed ends in a grey ⊗ where it failed."""
    fig, ax = plt.subplots(figsize=(6, 5))
    if len(ep.field_weights):  # a controller with no field (a planner, a walk) has none
        image = _field_image(ax, ep, -1)
        fig.colorbar(image, ax=ax, label="generator weight")
        ax.scatter(*ep.generators.T, s=4, c="k", marker="D", alpha=0.3)
    for a in range(ep.trajectory.shape[1]):
        xy = ep.trajectory[:, a]
        (line,) = ax.plot(*xy.T, lw=1.2)
        ax.plot(*xy[0], "o", mfc="none", color=line.get_color(), ms=8)
        alive = ~np.isnan(xy[:, 0])
        if alive.all():
            ax.plot(*xy[-1], "x", color=line.get_color(), ms=8, mew=2)
        else:
            end = xy[alive][-1]
            when = ep.failure_times[a]
            ax.plot(*end, "X", color="0.4", ms=11, mec="k", label=f"failed at {when:.0f} s")
    if not np.isnan(ep.failure_times).all():
        ax.legend(loc="upper right", fontsize=7)
    draw_area(ax, ep.config, ep.obstacles)
    if len(ep.field_times):
        ax.set_title(f"trajectories over the final field (t = {ep.field_times[-1]:g} s)")
    else:
        ax.set_title(f"trajectories ({ep.config.controller.kind})")
    return save(fig, path)


def field_snapshots(ep: Episode, path: Path, count: int = 4) -> Path:
    """The field at ``count`` times of the episode, and the agents there."""
    rows = np.unique(np.linspace(0, len(ep.field_times) - 1, count).round().astype(int))
    fig, axes = plt.subplots(
        1, len(rows), figsize=(3.6 * len(rows) + 1, 3.8), squeeze=False, layout="constrained"
    )
    for ax, row in zip(axes[0], rows, strict=True):
        image = _field_image(ax, ep, row)
        t = ep.field_times[row]
        sample = int(np.searchsorted(ep.times, t))
        ax.scatter(*ep.trajectory[min(sample, len(ep.times) - 1)].T, c="k", s=25, zorder=4)
        draw_area(ax, ep.config, ep.obstacles)
        label = "initial random field" if row == 0 else f"after the update at t = {t:g} s"
        ax.set_title(label, fontsize=10)
        if ax is not axes[0, 0]:
            ax.set_ylabel("")
    fig.colorbar(image, ax=list(axes[0]), label="generator weight", shrink=0.8)
    return save(fig, path)


def weight_response(
    cfg: Config,
    genome: np.ndarray,
    path: Path,
    previous_weight: float = 0.0,
    against: str | None = None,
) -> Path:
    """New weight versus one input (the paper's Figures 4-9: mean agent distance), every
    other input held (``physfield.inputs``: previous weight ``previous_weight``, the area's
    centre, no coverage yet). The band spans all generator positions when x or y is an
    input, otherwise 200 random draws of the other inputs over their ranges."""
    from physfield.inputs import INPUTS, held_inputs, sample_inputs

    names = list(cfg.policy.inputs)
    against = against or ("mean_distance" if "mean_distance" in names else names[0])
    if against not in names:
        raise ValueError(f"against: {against!r} is not one of the config's inputs {names}")
    k = names.index(against)
    info = INPUTS[against]
    d = np.linspace(info.low, info.high, 81)
    line = held_inputs(cfg, len(d), {"previous_weight": previous_weight / 100})
    line[:, k] = d
    responses = []
    if "x" in names or "y" in names:
        positions = np.linspace(0.025, 0.975, 20)
        px, py = np.meshgrid(positions, positions)
        for x, y in zip(px.ravel(), py.ravel(), strict=True):
            rows = line.copy()
            for name, value in (("x", x), ("y", y)):
                if name in names and name != against:
                    rows[:, names.index(name)] = value
            responses.append(policy_forward(cfg, genome, rows))
        band_label = "all positions"
    else:
        for draw in sample_inputs(cfg, 200, seed=1):
            rows = np.tile(draw, (len(d), 1))
            rows[:, k] = d
            responses.append(policy_forward(cfg, genome, rows))
        band_label = "other inputs over their ranges"
    spread = np.array(responses)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.fill_between(d, spread.min(axis=0), spread.max(axis=0), alpha=0.25, label=band_label)
    held = "generator at the centre" if "x" in names else "other inputs held"
    ax.plot(d, policy_forward(cfg, genome, line), lw=2, label=held)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_ylim(-105, 105)
    ax.set_xlabel(info.description)
    ax.set_ylabel("new weight")
    ax.set_title(f"network response (previous weight {previous_weight:g})")
    ax.legend()
    return save(fig, path)


def _read_history(run: Path) -> dict[str, np.ndarray]:
    from physfield.files import FileFormatError, read_text
    from physfield.rundir import RunDir

    path = run / RunDir.HISTORY
    rows = list(csv.DictReader(read_text(path, "history").splitlines()))
    columns = ("generation", "mean", "std", "max", "best_so_far")
    if not rows or any(c not in rows[0] for c in columns):
        raise FileFormatError(f"history {path}: has no rows, or lacks a column of {columns}")
    try:
        return {k: np.array([float(r[k]) for r in rows]) for k in columns}
    except (TypeError, ValueError):
        raise FileFormatError(f"history {path}: holds a value that is not a number") from None


def _fitness_label(runs: Sequence[Path]) -> str:
    """The axis label of the runs' fitness (coverage, unless every run scored idleness)."""
    from physfield.evolve import FITNESS_UNITS
    from physfield.rundir import RunDir

    dirs = [RunDir(Path(r)) for r in runs]
    kinds = {d.config().evolution.fitness for d in dirs if d.has_config}
    name, unit = FITNESS_UNITS[kinds.pop() if len(kinds) == 1 else "coverage"]
    return f"{name} ({unit})"


def learning_curve(runs: Sequence[Path], path: Path) -> Path:
    """Mean ± std and best coverage per generation, one colour per run."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for run in runs:
        h = _read_history(Path(run))
        g = h["generation"] + 1
        (line,) = ax.plot(g, h["mean"], lw=2, label=f"{Path(run).name}: mean")
        ax.fill_between(
            g, h["mean"] - h["std"], h["mean"] + h["std"], color=line.get_color(), alpha=0.2
        )
        ax.plot(
            g,
            h["max"],
            "--",
            color=line.get_color(),
            lw=1,
            label=f"{Path(run).name}: best of generation",
        )
    ax.set_xlabel("generation")
    # Generations are whole: ticks between them (1.25, 1.5) would name none.
    ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.set_ylabel(_fitness_label(runs))
    ax.set_title("learning curve: population mean ± std, and best")
    ax.legend(fontsize=8)
    return save(fig, path)


def coverage_over_time(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    path: Path,
    title: str = "",
    failures: np.ndarray | None = None,
    window: tuple[float, float] | None = None,
    ylabel: str = "covered area (m²)",
) -> Path:
    """Mean coverage over time with a 95% band, per controller: label → (times, (E, T)).
    ``failures`` (agent failure times) are ticked along the time axis, ``window`` shaded;
    ``ylabel`` names another curve drawn the same way (targets found, idleness)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if window is not None:
        ax.axvspan(*window, color="0.85", alpha=0.5, lw=0, label="failure window")
    if failures is not None and np.isfinite(failures).any():
        ticks = failures[np.isfinite(failures)]
        ax.plot(ticks, np.zeros_like(ticks), "|", color="0.2", ms=12, label="agent failures")
    for label, (times, values) in curves.items():
        mean = values.mean(axis=0)
        n = len(values)
        if n > 1:
            half = t_critical_95(n - 1) * values.std(axis=0, ddof=1) / np.sqrt(n)
        else:
            half = np.zeros_like(mean)
        (line,) = ax.plot(times, mean, lw=2, label=f"{label} (n = {n})")
        ax.fill_between(times, mean - half, mean + half, color=line.get_color(), alpha=0.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title or "coverage over time, mean and 95% CI")
    if len(curves) > 5:  # many methods: the legend goes beside the axes, not over the curves
        fig.set_size_inches(9.5, 4.5)
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
        fig.tight_layout()
    else:
        ax.legend()
    return save(fig, path)


def grouped_fractions(
    fractions: Mapping[str, Mapping[str, Mapping[str, Mapping[str, object]]]],
    path: Path,
    title: str = "",
    xlabel: str = "fraction of the coverable area covered",
    bounded: bool = True,
) -> Path:
    """One panel per world: each controller's mean fraction covered with its 95% interval,
    a bar per condition (world → condition → controller → ``describe``); ``bounded``: the
    axis runs from 0 to 1."""
    worlds = list(fractions)
    labels = list(next(iter(next(iter(fractions.values())).values())))
    fig, axes = plt.subplots(
        1, len(worlds), figsize=(5.2 * len(worlds), 0.42 * len(labels) + 1.4), squeeze=False
    )
    for ax, world in zip(axes[0], worlds, strict=True):
        conditions = list(fractions[world])
        height = 0.8 / len(conditions)
        for k, condition in enumerate(conditions):
            stats = [fractions[world][condition][label] for label in labels]
            means = np.array([float(st["mean"]) for st in stats])  # type: ignore[arg-type]
            lo = np.array([st["ci95"][0] for st in stats])  # type: ignore[index]
            hi = np.array([st["ci95"][1] for st in stats])  # type: ignore[index]
            y = np.arange(len(labels)) - 0.4 + (k + 0.5) * height
            ax.barh(y, means, height, xerr=[means - lo, hi - means], label=condition)
        ax.set_yticks(np.arange(len(labels)), labels, fontsize=8)
        ax.invert_yaxis()
        if bounded:
            ax.set_xlim(0, 1)
        ax.set_xlabel(xlabel)
        ax.set_title(world)
        ax.grid(axis="x", alpha=0.3)
    handles, names = axes[0][0].get_legend_handles_labels()
    # Two conditions a row, or one when a name is long: the legend stays on the page.
    columns = min(len(names), 2 if max(map(len, names)) <= 25 else 1)
    rows = math.ceil(len(names) / columns)
    fig.legend(handles, names, fontsize=8, loc="lower center", ncol=columns)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.06 * rows, 1, 1))
    return save(fig, path)


def comms_figure(
    coverage: Mapping[str, Mapping[str, Mapping[str, Mapping[str, object]]]],
    ranges: Sequence[float],
    losses: Sequence[float],
    label: Callable[[float, float], str],
    path: Path,
) -> Path:
    """Coverage against radio range, one panel per condition (rows) and loss (columns),
    one line per controller with its 95% interval; global comms at the right edge.
    ``coverage``: condition → setting label (``label(range, loss)``, or ``global``) →
    controller → ``describe`` summary."""
    conditions = list(coverage)
    fig, axes = plt.subplots(
        len(conditions),
        len(losses),
        figsize=(4.2 * len(losses), 3.6 * len(conditions)),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    far = max(ranges) * 2.5  # where global comms sits on the range axis
    xs = [*ranges, far]
    for row, condition in enumerate(conditions):
        by_setting = coverage[condition]
        for col, loss in enumerate(losses):
            ax = axes[row][col]
            labels = [*(label(r, loss) for r in ranges), "global"]
            for controller in by_setting["global"]:
                stats = [by_setting[label][controller] for label in labels]
                mean = np.array([float(s["mean"]) for s in stats])  # type: ignore[arg-type]
                lo = np.array([float(s["ci95"][0]) for s in stats])  # type: ignore[index]
                hi = np.array([float(s["ci95"][1]) for s in stats])  # type: ignore[index]
                (line,) = ax.plot(xs[:-1], mean[:-1], marker="o", ms=3, lw=1.5, label=controller)
                ax.fill_between(xs[:-1], lo[:-1], hi[:-1], color=line.get_color(), alpha=0.15)
                ax.errorbar(
                    [far],
                    mean[-1:],
                    yerr=[mean[-1:] - lo[-1:], hi[-1:] - mean[-1:]],
                    color=line.get_color(),
                    marker="s",
                    ms=4,
                    capsize=2,
                )
            ax.set_xscale("log")
            ax.set_xticks(xs, [*(f"{r:g}" for r in ranges), "global"])
            ax.minorticks_off()
            ax.set_title(f"{condition}, loss {loss:g}", fontsize=9)
            if row == len(conditions) - 1:
                ax.set_xlabel("radio range (m)")
            if col == 0:
                ax.set_ylabel("covered area (m²)")
    axes[0][-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.tight_layout()
    return save(fig, path)
