"""``physfield compare``: every controller on the same seeds, the same world and metric.

Episodes run on a backend: this machine's cores (a thread pool; each ``simulate`` call
releases the GIL) or a Dask cluster, with the same results.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from physfield.backend import Backend, LocalBackend, Progress
from physfield.config import CONTROLLERS, Config
from physfield.episode import (
    DETECTION_METRICS,
    ENERGY_METRICS,
    Episode,
    atomic_write,
    coverage_curves,
)
from physfield.errors import ArgumentError
from physfield.genomes import GenomeSource, genome_of, network_of, parse_source
from physfield.registry import controller, controllers
from physfield.stats import describe

__all__ = [
    "COMMS_METRICS",
    "CONTROLLER_NOTES",
    "METRICS",
    "SENSING_METRICS",
    "ControllerSpec",
    "baseline_specs",
    "compare",
    "compare_sensors",
    "csv_bytes",
    "field_spec",
    "markdown_report",
    "markdown_table",
    "metrics_of",
    "parse_controllers",
    "replanning_spec",
    "write_results",
]

METRICS = (
    "coverage_m2",
    "coverage_fraction",
    "time_to_50",
    "time_to_90",
    "redundancy",
    "contacts",
    "distance_flown",
    "idleness_mean",
    "idleness_worst",
    "messages",
    "message_bytes",
    "belief_staleness",
    "stale_redundant_m2",
    *DETECTION_METRICS,
    "moving_contacts",
    "known_fraction",
    "obstacle_contacts",
    "replans",
    *ENERGY_METRICS,
)

#: The metrics of sensed maps (docs/maps.md#unknown-maps), shown only where obstacles were.
SENSING_METRICS = ("known_fraction", "obstacle_contacts", "replans")
#: The metrics of local comms (docs/comms.md), zero without radios.
COMMS_METRICS = ("messages", "message_bytes", "belief_staleness", "stale_redundant_m2")

# What a reader must know to read a row fairly: the registry's notes on the methods that
# do not sweep.
CONTROLLER_NOTES = {c.kind: c.note for c in controllers() if c.note}


@dataclass(frozen=True)
class ControllerSpec:
    """A controller to compare: its kind, and for ``physfield`` the genome it runs."""

    label: str
    kind: str
    genome: np.ndarray | None = None
    # Further config values for this controller alone, e.g. lawnmower replanning.
    overrides: tuple[tuple[str, object], ...] = ()


def parse_controllers(text: str, cfg: Config | None = None) -> list[ControllerSpec]:
    """``physfield:FILE,static-field,...``: a genome file, run directory or
    ``shipped:RECIPE`` after a colon, run on its own network (``field_spec``)."""
    specs = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        kind, _, source = item.partition(":")
        if kind not in CONTROLLERS:
            raise ArgumentError(
                "controllers", repr(kind), f"unknown, choose from {list(CONTROLLERS)}"
            )
        if controller(kind).needs_genome and not source:
            raise ArgumentError("controllers", kind, f"needs a genome: {kind}:FILE_OR_RUN")
        if source:
            specs.append(field_spec(item, parse_source(source, "controllers"), cfg))
        else:
            specs.append(ControllerSpec(label=kind, kind=kind))
    if not specs:
        raise ArgumentError("controllers", repr(text), "name at least one controller")
    return specs


def baseline_specs(kinds: Iterable[str]) -> list[ControllerSpec]:
    """A spec per kind (none may need a genome), labelled by its kind; a controller that
    replans is followed by its replanning twin, labelled ``"<kind> (replan)"``."""
    specs = []
    for kind in kinds:
        info = controller(kind)
        if info.needs_genome:
            raise ArgumentError("controllers", kind, "needs a genome: use field_spec")
        specs.append(ControllerSpec(kind, kind))
        if info.replan_key:
            specs.append(replanning_spec(kind))
    return specs


def replanning_spec(kind: str) -> ControllerSpec:
    """``kind`` with replanning on, labelled ``"<kind> (replan)"`` (a kind that replans)."""
    key = controller(kind).replan_key
    if key is None:
        raise ArgumentError("controllers", kind, "does not replan")
    return ControllerSpec(f"{kind} (replan)", kind, None, ((key, True),))


def field_spec(label: str, source: GenomeSource, cfg: Config | None) -> ControllerSpec:
    """The field of the genome at ``source``, run beside other controllers: a run
    directory or a shipped genome brings its own network (inputs, hidden layers) as
    overrides; a file runs on ``cfg``'s (on the world's own, with no ``cfg``)."""
    network = tuple(network_of(source, cfg).items())
    return ControllerSpec(label, "physfield", genome_of(source), network)


def csv_bytes(header: list[str], rows: Iterable[list[object]]) -> bytes:
    """A CSV table, one line per row, floats as ``repr`` (they read back exactly)."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(v) if isinstance(v, float) else v for v in row])
    return text.getvalue().encode()


def compare(
    cfg: Config,
    specs: list[ControllerSpec],
    seeds: list[int],
    backend: Backend | None = None,
    progress: Progress | None = None,
) -> dict[str, list[Episode]]:
    """Every controller on every seed, in parallel; episodes per controller in seed order.
    ``progress`` counts the episodes finished."""
    jobs = []
    for spec in specs:
        own = cfg.with_overrides({"controller.kind": spec.kind, **dict(spec.overrides)})
        jobs += [(own, spec.genome, seed) for seed in seeds]
    episodes = (backend or LocalBackend()).simulate_many(jobs, progress)
    n = len(seeds)
    return {spec.label: episodes[i * n : (i + 1) * n] for i, spec in enumerate(specs)}


def compare_sensors(
    cfg: Config,
    specs: list[ControllerSpec],
    seeds: list[int],
    sensor_radii: list[float],
    backend: Backend | None = None,
) -> dict[float, dict[str, list[Episode]]]:
    """``compare`` once per coverage sensor radius (0 = the paper's cell under the agent)."""
    return {
        r: compare(cfg.with_overrides({"coverage.sensor_radius": r}), specs, seeds, backend)
        for r in sensor_radii
    }


def sensor_title(radius: float) -> str:
    if radius == 0:
        return "sensor_radius = 0: the cell under each agent's centre (the paper's metric)"
    return f"sensor_radius = {radius:g} m: every cell whose centre is within {radius:g} m"


def _cell(values: np.ndarray) -> str:
    finite = values[np.isfinite(values)]
    if len(finite) == 0:
        return "never"
    stats = describe(finite)
    half = (stats["ci95"][1] - stats["ci95"][0]) / 2 if len(finite) > 1 else math.nan
    text = f"{stats['mean']:.3g} ± {half:.2g}" if math.isfinite(half) else f"{stats['mean']:.3g}"
    return text if len(finite) == len(values) else f"{text} ({len(finite)}/{len(values)})"


def metrics_of(results: dict[str, list[Episode]], comms: bool = False) -> tuple[str, ...]:
    """The metrics the results have: the target metrics only where the episodes had
    targets, contacts with moving obstacles only where there were any, the sensed-map
    metrics only where obstacles were sensed, and the comms metrics only where radios were
    local (always, with ``comms``: an experiment's episodes.csv keeps its columns), and the
    battery metrics only where agents had batteries."""
    episodes = [ep for eps in results.values() for ep in eps]
    targets = any(ep.config.targets.count > 0 for ep in episodes)
    moving = any(ep.config.area.moving_obstacles for ep in episodes)
    sensed = any(ep.config.sensing.obstacles == "sensed" for ep in episodes)
    radios = comms or any(ep.config.comms.mode == "local" for ep in episodes)
    left_out = (() if targets else DETECTION_METRICS) + (() if moving else ("moving_contacts",))
    left_out += (() if sensed else SENSING_METRICS) + (() if radios else COMMS_METRICS)
    batteries = any(ep.config.energy.capacity > 0 for ep in episodes)
    left_out += () if batteries else ENERGY_METRICS
    return tuple(m for m in METRICS if m not in left_out)


def markdown_table(results: dict[str, list[Episode]]) -> str:
    """Mean ± 95% CI half-width of every metric per controller; "(k/n)" where only k of n
    episodes reached the mark."""
    metrics = metrics_of(results)
    header = "| controller | " + " | ".join(metrics) + " |"
    lines = [header, "|" + "---|" * (len(metrics) + 1)]
    for label, episodes in results.items():
        cells = [_cell(np.array([ep.metrics()[m] for ep in episodes])) for m in metrics]
        shown = f"{label} ({CONTROLLER_NOTES[label]})" if label in CONTROLLER_NOTES else label
        lines.append(f"| {shown} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_report(by_sensor: dict[float, dict[str, list[Episode]]]) -> str:
    """One table per sensor radius, each under its title."""
    return "\n".join(
        f"### {sensor_title(r)}\n\n{markdown_table(results)}" for r, results in by_sensor.items()
    )


def write_results(by_sensor: dict[float, dict[str, list[Episode]]], out: Path) -> list[Path]:
    """compare.csv (one row per episode and sensor radius), compare.md (a table per sensor
    radius), and the coverage-over-time figure of the first sensor radius."""
    metrics = metrics_of(next(iter(by_sensor.values())))
    rows = (
        [label, radius, ep.seed, *(ep.metrics()[m] for m in metrics)]
        for radius, results in by_sensor.items()
        for label, episodes in results.items()
        for ep in episodes
    )
    table = csv_bytes(["controller", "sensor_radius", "seed", *metrics], rows)
    out.mkdir(parents=True, exist_ok=True)
    md = markdown_report(by_sensor).encode()
    results = next(iter(by_sensor.values()))
    atomic_write(out / "compare.csv", lambda f: f.write(table))
    atomic_write(out / "compare.md", lambda f: f.write(md))
    files = [out / "compare.csv", out / "compare.md"]
    try:
        from physfield import plot
    except ImportError:
        return files
    curves = {label: coverage_curves(eps) for label, eps in results.items()}
    n = len(next(iter(results.values())))
    files.append(
        plot.coverage_over_time(curves, out / "coverage_over_time", f"{n} seeds, mean and 95% CI")
    )
    return files
