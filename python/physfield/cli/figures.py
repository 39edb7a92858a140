"""``physfield plot`` and ``physfield animate``: figures of runs and episodes."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click

from physfield.cli.options import has_extra, out_option, require_extra
from physfield.episode import Episode


def try_figures(make: Callable[[], list[Path]]) -> list[Path]:
    """Figures when the plot extra is installed; a note, not a failure, when it is not."""
    if not has_extra("plot"):
        click.echo("(no figures: pip install 'physfield[plot]')", err=True)
        return []
    return make()


@click.command("plot")
@click.argument("sources", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@out_option(None, "Folder for the figures (default: figures/ beside the first source).")
@click.option(
    "--response-input",
    "response_input",
    default=None,
    help="Draw the weight response against this policy input (default: mean_distance, or "
    "the first input), the others held.",
)
@click.option(
    "--generation",
    "generations",
    type=click.IntRange(min=0),
    multiple=True,
    help="Also draw the response of this generation's best genome (repeatable; runs only).",
)
def plot_command(
    sources: tuple[Path, ...],
    out: Path | None,
    generations: tuple[int, ...],
    response_input: str | None,
) -> None:
    """Write every figure that applies to run directories or episode files.

    A run gives its learning curve (several runs: overlaid), its best genome's response,
    one of its episodes and its coverage over time against random genomes and the static
    field; an episode.npz gives its heatmap, trajectories, field snapshots and response.
    """
    require_extra("plot", "plotting")
    from physfield.figures import episode_figures, is_run, run_figures

    runs = [s for s in sources if is_run(s)]
    episodes = [s for s in sources if not is_run(s)]
    for e in episodes:
        if e.is_dir() and not (e / "episode.npz").exists():
            raise click.BadParameter(
                f"{e}: neither a run directory nor a directory holding episode.npz"
            )
    first = sources[0]
    out = out or (first / "figures" if first.is_dir() else first.parent / "figures")
    if generations and not runs:
        raise click.BadParameter("--generation needs a run directory")
    files = run_figures(runs, out, generations, response_input) if runs else []
    for e in episodes:
        stem = "episode" if e.is_dir() else e.stem
        files += episode_figures(Episode.load(e), out, stem=stem, against=response_input)
    for f in files:
        click.echo(str(f))


@click.command("animate")
@click.argument("episode", type=click.Path(exists=True, path_type=Path))
@out_option(None, "file.gif (Pillow), or file.mp4 when ffmpeg is installed.", file=True)
@click.option(
    "--fps", type=click.IntRange(1, 60), default=10, show_default=True, help="Frames per second."
)
@click.option(
    "--speed",
    type=click.FloatRange(min=0.1),
    default=10.0,
    show_default=True,
    help="Simulated seconds per second of animation.",
)
def animate_command(episode: Path, out: Path, fps: int, speed: float) -> None:
    """Animate an episode.npz (or the directory `physfield simulate --out` wrote): agents
    over the field weights, covered cells filling in."""
    require_extra("plot", "animation")
    from physfield.animate import animate

    path, frames = animate(Episode.load(episode), out, fps=fps, speed=speed)
    click.echo(f"wrote {path} ({frames} frames)")
