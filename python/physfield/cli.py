"""The ``physfield`` command line (SPEC section 6): one verb per job."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import click
import numpy as np

from physfield.backend import Backend, open_backend
from physfield.config import Config, presets
from physfield.episode import Episode
from physfield.errors import PhysFieldError
from physfield.evolve import GenerationRecord, Interrupted
from physfield.simulation import genome_size, simulate

__all__ = ["main"]

T = TypeVar("T")


def _parse_sets(values: tuple[str, ...]) -> dict[str, object]:
    import tomllib

    overrides: dict[str, object] = {}
    for item in values:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise click.BadParameter(f"{item!r}: expected section.key=value", param_hint="--set")
        try:
            overrides[key.strip()] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            overrides[key.strip()] = raw
    return overrides


def load_config(preset: str | None, config: Path | None, sets: tuple[str, ...]) -> Config:
    """The config from ``--preset`` or ``--config``, then each ``--set`` applied."""
    if preset and config:
        raise click.UsageError("give --preset or --config, not both")
    cfg = Config.from_toml(config) if config else Config.preset(preset or "paper")
    return cfg.with_overrides(_parse_sets(sets)) if sets else cfg


def load_genome(path: Path) -> np.ndarray:
    """A genome from a ``.npy`` array, an ``.npz`` holding a ``genome`` array, a run
    directory (its ``best.npz``) or an exported ``policy.json``."""
    from physfield.files import FileFormatError, read_npy_or_npz, read_policy_json

    if path.is_dir():
        path = path / "best.npz"
    if path.suffix == ".json":
        return read_policy_json(path)
    data = read_npy_or_npz(path, "genome file")
    if isinstance(data, dict):
        if "genome" not in data:
            raise FileFormatError(f"genome file {path}: has no 'genome' array")
        data = data["genome"]
    if data.dtype.kind not in "fiu" or data.ndim != 1:
        raise FileFormatError(
            f"genome file {path}: must hold a 1-D array of numbers, got {data.dtype} "
            f"of shape {data.shape}"
        )
    genome = np.asarray(data, dtype=np.float64)
    if not np.isfinite(genome).all():
        raise FileFormatError(f"genome file {path}: holds NaN or infinite genes")
    return genome


config_options = [
    click.option(
        "--preset",
        type=click.Choice(presets()),
        default=None,
        help="Built-in config (default: paper).",
    ),
    click.option(
        "--config",
        "config_file",
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        help="TOML config file instead of a preset.",
    ),
    click.option(
        "--set",
        "sets",
        multiple=True,
        metavar="SECTION.KEY=VALUE",
        help="Override one config value, e.g. --set agents.count=8 (repeatable).",
    ),
]


def stacked(options: list[Callable[[Any], Any]]) -> Callable[[Any], Any]:
    """One decorator applying ``options`` in order (the first shows first in --help)."""

    def apply(f: Any) -> Any:
        for option in reversed(options):
            f = option(f)
        return f

    return apply


with_config_options = stacked(config_options)


cluster_options = [
    click.option(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="Run the episodes on this Dask scheduler's workers (pip install "
        "'physfield[distributed]'); the results are the same as here.",
    ),
    click.option(
        "--worker-wait",
        "worker_wait",
        type=click.FloatRange(min=0.1, max=86_400.0),
        default=60.0,
        show_default=True,
        help="Seconds to wait for a Dask worker (or a lost scheduler) before stopping.",
    ),
]


with_cluster_options = stacked(cluster_options)


@contextmanager
def backend_for(scheduler: str | None, worker_wait: float) -> Iterator[Backend]:
    """This machine's cores, or the Dask cluster at ``scheduler``, closed afterwards."""
    backend = open_backend(scheduler, worker_wait)
    try:
        yield backend
    finally:
        backend.close()


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """PhysField: multi-agent area coverage with dynamic global potential fields."""


@cli.command("simulate")
@with_config_options
@click.option(
    "--genome",
    type=click.Path(exists=True, path_type=Path),
    help="Genome: a .npy, an .npz with a 'genome' array (a run's best.npz), a run "
    "directory, or an exported policy.json.",
)
@click.option(
    "--random",
    "random_genome",
    is_flag=True,
    help="Use a random genome, genes ~ N(0, 1) drawn from the seed.",
)
@click.option(
    "--seed",
    type=click.IntRange(0, 2**64 - 1),
    default=0,
    show_default=True,
    help="Episode seed: initial weights, start positions, noise.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/episode"),
    show_default=True,
    help="Directory for episode.npz.",
)
def simulate_cmd(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: Path | None,
    random_genome: bool,
    seed: int,
    out: Path,
) -> None:
    """Run one episode and save it as OUT/episode.npz.

    Without --genome or --random the field is static: the random initial weights are
    never updated.
    """
    if genome and random_genome:
        raise click.UsageError("give --genome or --random, not both")
    cfg = load_config(preset, config_file, sets)
    genes = None
    if genome:
        genes = load_genome(genome)
    elif random_genome:
        genes = np.random.default_rng(seed).standard_normal(genome_size(cfg))
    ep = simulate(cfg, genes, seed)
    path = ep.save(out / "episode.npz")
    figures = _try_figures(lambda: _episode_figures(ep, out / "figures"))
    kind = "static field" if genes is None else ("random genome" if random_genome else "genome")
    click.echo(
        f"coverage {ep.coverage_m2:.1f} m² ({100 * ep.coverage_fraction:.1f}%) in "
        f"{cfg.episode.duration:g} s, {kind}, seed {seed}"
    )
    click.echo(f"simulated {ep.realtime_factor:,.0f}× faster than real time")
    click.echo(
        f"wrote {path}" + (f" and {len(figures)} figures in {out / 'figures'}" if figures else "")
    )


def _episode_figures(ep: Episode, out: Path) -> list[Path]:
    from physfield.figures import episode_figures

    return episode_figures(ep, out)


def _try_figures(make: Callable[[], list[Path]]) -> list[Path]:
    """Figures when matplotlib is installed; a note, not a failure, when it is not."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        click.echo("(no figures: pip install 'physfield[plot]')", err=True)
        return []
    return make()


def _plot_extra() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise click.ClickException(
            "plotting needs matplotlib: pip install 'physfield[plot]'"
        ) from None


@cli.command("plot")
@click.argument("sources", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Folder for the figures (default: figures/ beside the first source).",
)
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
def plot_cmd(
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
    _plot_extra()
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


@cli.command("animate")
@click.argument("episode", type=click.Path(exists=True, path_type=Path))
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="file.gif (Pillow), or file.mp4 when ffmpeg is installed.",
)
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
def animate_cmd(episode: Path, out: Path, fps: int, speed: float) -> None:
    """Animate an episode.npz (or the directory `physfield simulate --out` wrote): agents
    over the field weights, covered cells filling in."""
    _plot_extra()
    from physfield.animate import animate

    path, frames = animate(Episode.load(episode), out, fps=fps, speed=speed)
    click.echo(f"wrote {path} ({frames} frames)")


@cli.group("experiment")
def experiment() -> None:
    """Experiments of the paper, reproduced."""


@experiment.command("shapes")
@with_config_options
@click.option(
    "--seeds",
    type=click.IntRange(2, 10_000),
    default=30,
    show_default=True,
    help="Episodes per shape, the same seeds for every shape.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/shapes"),
    show_default=True,
    help="Folder for the results.",
)
@with_cluster_options
def shapes_cmd(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Weight-vs-distance response shapes (Section VI): fit each into a genome, run each on
    the same seeds, and write shapes.csv, shapes.md and a figure. Needs torch and matplotlib."""
    _plot_extra()
    try:
        from physfield.experiment import run_shapes
    except ImportError:
        raise click.ClickException(
            "the experiment needs torch: pip install 'physfield[torch]'"
        ) from None
    cfg = load_config(preset, config_file, sets)
    with backend_for(scheduler, worker_wait) as backend:
        run_shapes(cfg, seeds, out, backend=backend)
    click.echo((out / "shapes.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (shapes.csv, shapes.md, shapes.png, shapes.svg)")


@experiment.command("failures")
@with_config_options
@click.option(
    "--genome",
    type=click.Path(exists=True, path_type=Path),
    required=True,
    help="The evolved field: a run directory (its config is used unless --preset, --config "
    "or --set is given), best.npz, .npy or policy.json.",
)
@click.option(
    "--seeds",
    type=click.IntRange(2, 10_000),
    default=30,
    show_default=True,
    help="Episodes per controller and condition, the same seeds for all.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/failures"),
    show_default=True,
    help="Folder for failures.csv, failures.md and the figure.",
)
@with_cluster_options
def failures_cmd(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: Path,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller (the genome's field, coverage-field, the walks, PherPhys, StiCo,
    repulsive, static field, lawnmower with and without replanning) on the same seeds,
    without and with agents failing mid-run (the config's failures, or 2 agents in
    [20, 60] s). Writes failures.csv, failures.md and coverage over time."""
    from physfield.evolve import CONFIG
    from physfield.experiment import run_failures

    if genome.is_dir() and not (preset or config_file or sets):
        cfg = Config.from_toml(genome / CONFIG)
    else:
        cfg = load_config(preset, config_file, sets)
    genes = load_genome(genome)
    with backend_for(scheduler, worker_wait) as backend:
        run_failures(cfg, genes, seeds, out, backend=backend)
    click.echo((out / "failures.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (failures.csv, failures.md, failures_coverage.png)")


@experiment.command("maps")
@with_config_options
@click.option(
    "--genome",
    type=click.Path(exists=True, path_type=Path),
    required=True,
    help="The field evolved on maps: a run directory (its config is used unless --preset, "
    "--config or --set is given; its training maps give the generalization gap), best.npz, "
    ".npy or policy.json.",
)
@click.option(
    "--without-maps",
    type=click.Path(exists=True, path_type=Path),
    help="A genome evolved without maps, run beside it: a run directory (say of "
    "coverage-30s; its network's inputs are used) or a genome file for this config's network.",
)
@click.option(
    "--seeds",
    type=click.IntRange(2, 10_000),
    default=30,
    show_default=True,
    help="Held-out maps per controller and condition, the same maps for all.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/maps"),
    show_default=True,
    help="Folder for maps.csv, maps.md and the gallery.",
)
@with_cluster_options
def maps_cmd(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: Path,
    without_maps: Path | None,
    seeds: int,
    out: Path,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Every controller (the genome's field, coverage-field, the correlated walk, PherPhys,
    StiCo, the lawnmower with and without replanning) on the same held-out random maps,
    sparse and dense, without and with agents failing. Writes maps.csv, maps.md (with the
    field's generalization gap) and a gallery of six test maps."""
    from physfield.compare import ControllerSpec
    from physfield.evolve import CONFIG
    from physfield.maps import run_maps, training_seeds

    run_config = Config.from_toml(genome / CONFIG) if genome.is_dir() else None
    if run_config is not None and not (preset or config_file or sets):
        cfg = run_config
    else:
        cfg = load_config(preset, config_file, sets)
    if cfg.area.random_obstacles is None:
        raise click.ClickException(
            "the maps experiment needs random maps: use --preset maps, or set area.random_obstacles"
        )
    train = training_seeds(run_config, seeds) if run_config is not None else None
    others = None
    if without_maps:
        # A run directory brings its own network (inputs, hidden layers); a file runs on
        # this config's.
        own = Config.from_toml(without_maps / CONFIG) if without_maps.is_dir() else cfg
        policy = tuple((f"policy.{k}", v) for k, v in own.policy.model_dump(mode="json").items())
        genes = load_genome(without_maps)
        others = [ControllerSpec("evolved without maps", "physfield", genes, policy)]
    with backend_for(scheduler, worker_wait) as backend:
        run_maps(cfg, load_genome(genome), seeds, out, backend=backend, train=train, others=others)
    click.echo((out / "maps.md").read_text(), nl=False)
    click.echo(f"wrote {out}/ (maps.csv, maps.md, maps_gallery.png)")


@cli.command("bench")
@click.option("--evolve", is_flag=True, help="Time whole 50 × 20 evolve runs instead (minutes).")
@click.option(
    "--cluster",
    is_flag=True,
    help="Time a GA generation on local Dask clusters of 1 and 2 workers against local "
    "evaluate instead (needs the distributed extra).",
)
@click.option(
    "--envs",
    is_flag=True,
    help="Time the RL environments' batched steps instead (needs the rl extra).",
)
def bench_cmd(evolve: bool, cluster: bool, envs: bool) -> None:
    """Print the speed figures: field kernel per pair, one paper episode on one core, and
    evaluate throughput on one core versus all (criterion has the same in cargo bench)."""
    from physfield import bench

    bench.main(evolve=evolve, cluster=cluster, envs=envs)


ALL_CONTROLLERS = "static-field,random-walk,correlated-walk,repulsive,pherphys,stico,lawnmower"


@cli.command("compare")
@with_config_options
@click.option(
    "--controllers",
    default=ALL_CONTROLLERS,
    show_default=True,
    help="Comma-separated; physfield:FILE_OR_RUN runs a genome (e.g. runs/demo/best.npz).",
)
@click.option(
    "--seeds",
    type=click.IntRange(1, 100_000),
    default=30,
    show_default=True,
    help="Episodes per controller, the same seeds for all.",
)
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=0,
    show_default=True,
    help="Where the episode seeds are drawn from.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("runs/compare"),
    show_default=True,
    help="Folder for compare.csv, compare.md and the figure.",
)
@click.option(
    "--sensor-radius",
    "sensor_radius",
    type=click.FloatRange(min=0.0, max=1.0e3),
    default=1.0,
    show_default=True,
    help="Also score every controller with this coverage sensor radius, metres, beside the "
    "config's own (a second table; equal to it: one table).",
)
@with_cluster_options
def compare_cmd(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    controllers: str,
    seeds: int,
    seed: int,
    out: Path,
    sensor_radius: float,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Run several controllers on the same seeds and compare coverage, time to 50% and
    90%, redundancy, contacts and distance flown (mean ± 95% CI).

    Each controller is scored twice: with the config's coverage sensor (the paper's: the
    cell under the agent) and with --sensor-radius, so that deployment methods, which
    stop once spread out, are seen fairly too."""
    from physfield.compare import (
        compare_sensors,
        markdown_report,
        parse_controllers,
        write_results,
    )

    cfg = load_config(preset, config_file, sets)
    specs = parse_controllers(controllers, load_genome)
    episode_seeds = [
        int(s) for s in np.random.SeedSequence([seed, 5]).generate_state(seeds, np.uint64)
    ]
    radii = list(dict.fromkeys([cfg.coverage.sensor_radius, sensor_radius]))
    with backend_for(scheduler, worker_wait) as backend:
        results = compare_sensors(cfg, specs, episode_seeds, radii, backend)
    files = write_results(results, out)
    click.echo(markdown_report(results), nl=False)
    click.echo(f"wrote {', '.join(str(f) for f in files)}")


@cli.command("evolve")
@with_config_options
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=None,
    help="Run directory (default: runs/<timestamp>).",
)
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=None,
    help="Run seed: initial population, episode seeds, test seeds [evolution.seed].",
)
@click.option(
    "--optimizer",
    type=click.Choice(["ga", "cma"]),
    default=None,
    help="The paper's GA or CMA-ES [evolution.optimizer].",
)
@click.option("--population", type=int, default=None, help="Individuals per generation [50].")
@click.option("--generations", type=int, default=None, help="Generations [20].")
@click.option(
    "--episodes",
    type=int,
    default=None,
    help="Episodes per fitness evaluation [evolution.episodes_per_eval, 1].",
)
@click.option(
    "--test-seeds",
    type=int,
    default=None,
    help="Fresh seeds for the final best-vs-random comparison [20].",
)
@click.option(
    "--resume",
    "resume_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Continue the run in this directory where it stopped.",
)
@click.option("--quiet", is_flag=True, help="Print only the final summary.")
@with_cluster_options
def evolve_cmd(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    out: Path | None,
    seed: int | None,
    optimizer: str | None,
    population: int | None,
    generations: int | None,
    episodes: int | None,
    test_seeds: int | None,
    resume_dir: Path | None,
    quiet: bool,
    scheduler: str | None,
    worker_wait: float,
) -> None:
    """Evolve the field policy and write a run directory.

    The run directory holds config.toml, history.csv, history.npz (every generation's best
    genome), best.npz, checkpoint.npz, .lock and, at the end, summary.json (the best genome
    against random genomes and the static field).
    """
    from physfield.evolve import CONFIG, evolve

    knobs = {
        "evolution.seed": seed,
        "evolution.optimizer": optimizer,
        "evolution.population": population,
        "evolution.generations": generations,
        "evolution.episodes_per_eval": episodes,
        "evolution.test_seeds": test_seeds,
    }
    overrides = {k: v for k, v in knobs.items() if v is not None}
    if resume_dir is not None:
        if out is not None and out != resume_dir:
            raise click.UsageError("--resume names the run directory; drop --out")
        out = resume_dir
        given = preset or config_file or sets or overrides
        stored = resume_dir / CONFIG
        if not given and stored.exists():
            cfg = Config.from_toml(stored)
        else:
            cfg = load_config(preset, config_file, sets).with_overrides(overrides)
    else:
        cfg = load_config(preset, config_file, sets).with_overrides(overrides)
        if out is None:
            out = Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    progress = EvolveProgress(cfg, quiet=quiet, on_terminal=sys.stdout.isatty())
    with backend_for(scheduler, worker_wait) as backend, progress:
        summary = _run_interruptibly(
            lambda stop: evolve(
                cfg,
                out,
                resume=resume_dir is not None,
                on_generation=progress.generation,
                should_stop=stop,
                backend=backend,
                on_episodes=progress.episodes,
            )
        )
    b, r, s = summary["best"], summary["random_genomes"], summary["static_field"]
    click.echo(
        f"best genome {b['mean']:.1f} m² [{b['ci95'][0]:.1f}, {b['ci95'][1]:.1f}], "
        f"random genomes {r['mean']:.1f} [{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}], "
        f"static field {s['mean']:.1f} [{s['ci95'][0]:.1f}, {s['ci95'][1]:.1f}] "
        f"on {b['n']} test seeds ({100 * summary['best_over_random']:+.0f}% over random)"
    )
    click.echo(f"wrote {out}/ (config.toml, history.csv, history.npz, best.npz, summary.json)")


class EvolveProgress:
    """What ``evolve`` prints as it runs. On a terminal: a tqdm bar counting finished
    episodes (so long episodes and big populations, here or on a cluster, do not sit
    silent for a generation), with the last generation's statistics. Elsewhere (a log
    file, CI): one plain line per generation."""

    def __init__(self, cfg: Config, quiet: bool, on_terminal: bool) -> None:
        e = cfg.evolution
        self.generations = e.generations
        self.total = e.generations * e.population * e.episodes_per_eval
        self.quiet, self.on_terminal = quiet, on_terminal
        self.bar: Any = None

    def __enter__(self) -> EvolveProgress:
        if self.on_terminal and not self.quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="ep", dynamic_ncols=True, leave=True)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()

    def episodes(self, done: int) -> None:
        if self.bar is not None:
            # On resume the first count jumps over the generations already done.
            self.bar.update(done - self.bar.n)

    def generation(self, r: GenerationRecord) -> None:
        if self.quiet:
            return
        done = r.generation + 1
        stats = f"mean {r.mean:6.1f} m²  max {r.max:6.1f} m²  best {r.best_so_far:6.1f} m²"
        if self.bar is not None:
            self.bar.set_description(f"generation {done}/{self.generations}")
            self.bar.set_postfix_str(stats, refresh=True)
        else:
            click.echo(f"generation {done:>3}/{self.generations}  {stats}  {r.wall_seconds:6.1f} s")


def _run_interruptibly(work: Callable[[Callable[[], bool]], T]) -> T:
    """Runs ``work(should_stop)`` in a worker thread, so Ctrl-C is seen at once even while
    the core computes with the GIL released. The first Ctrl-C asks ``work`` to stop after
    its current whole generation (it then raises ``Interrupted``); a second one exits
    at once with 130, the last whole checkpoint on disk (files are replaced atomically)."""
    stop = threading.Event()
    outcome: dict[str, Any] = {}

    def target() -> None:
        try:
            outcome["value"] = work(stop.is_set)
        except BaseException as err:  # handed to the main thread below
            outcome["error"] = err

    def on_sigint(signum: int, frame: object) -> None:
        if stop.is_set():
            click.echo("\nstopped; the last whole generation's checkpoint is kept", err=True)
            os._exit(130)
        stop.set()
        click.echo("\nstopping after this generation (Ctrl-C again to stop now)", err=True)

    worker = threading.Thread(target=target, daemon=True)
    # Kept until the process ends: a second Ctrl-C while the command winds up still exits
    # at once with 130 instead of a traceback.
    signal.signal(signal.SIGINT, on_sigint)
    worker.start()
    while worker.is_alive():
        worker.join(timeout=0.1)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]  # type: ignore[no-any-return]


@cli.command("export")
@click.argument("source", type=click.Path(exists=True, path_type=Path))
@with_config_options
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="The torch.export file to write (e.g. policy.pt2); the JSON goes beside it.",
)
def export_cmd(
    source: Path, preset: str | None, config_file: Path | None, sets: tuple[str, ...], out: Path
) -> None:
    """Export a genome for a robot: SOURCE is a run directory or a genome file.

    Writes OUT, a torch.export program that maps (M, 4) float64 inputs to (M,) new generator
    weights and loads with plain torch (torch.export.load(OUT).module()), and OUT.json, the
    weights with their layout for robots without torch. Needs the torch extra.
    """
    try:
        from physfield.torch import export_policy
    except ImportError:
        raise click.ClickException("export needs torch: pip install 'physfield[torch]'") from None
    from physfield.evolve import BEST, CONFIG

    if source.is_dir():
        if preset or config_file or sets:
            raise click.UsageError(
                "a run directory brings its own config; drop --preset/--config/--set"
            )
        cfg = Config.from_toml(source / CONFIG)
        genome = load_genome(source / BEST)
    else:
        cfg = load_config(preset, config_file, sets)
        genome = load_genome(source)
    program, weights = export_policy(cfg, genome, out)
    click.echo(f"wrote {program} and {weights}")


def main() -> None:
    """Entry point: runs the CLI, turning PhysField errors into one-line messages."""
    try:
        cli(standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):
        raise SystemExit(130) from None
    except click.ClickException as err:
        hint = " (see --help)" if isinstance(err, click.UsageError) else ""
        click.echo(f"error: {err.format_message()}{hint}", err=True)
        raise SystemExit(err.exit_code) from None
    except Interrupted as err:
        click.echo(f"{err}", err=True)
        raise SystemExit(130) from None
    except PhysFieldError as err:
        click.echo(f"error: {err}", err=True)
        raise SystemExit(2) from None
    except OSError as err:
        click.echo(f"error: {err}", err=True)
        raise SystemExit(1) from None


if __name__ == "__main__":
    main()
