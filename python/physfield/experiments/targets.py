"""``physfield experiment targets``: every controller searching for the same moving
targets on held-out seeds, drifting and evasive. The experiment is a file in the package
(``files/targets.toml``), run by the runner; this module writes its table (the mean time
to detection, to the last detection and to the first, the fraction found, each mean [95%
CI]) and figures: targets found over time, and the mean idleness over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec, csv_bytes
from physfield.config import Config
from physfield.episode import (
    DETECTION_METRICS,
    Episode,
    coverage_curves,
    found_curves,
)
from physfield.experiments.runner import (
    ExperimentProgress,
    run_experiment,
    shipped,
    write_results,
    write_tables,
)
from physfield.stats import describe, interval, verdict

__all__ = ["run_targets"]

#: The table's columns: metric, heading, decimals.
COLUMNS = (
    ("detection_mean", "mean time to detection (s)", 1),
    ("time_to_all", "time to find all (s)", 1),
    ("time_to_first", "time to the first (s)", 1),
    ("found_fraction", "found", 2),
)


def run_targets(
    cfg: Config,
    genome: np.ndarray | None,
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
    progress: ExperimentProgress | None = None,
    field: ControllerSpec | None = None,
) -> dict[str, dict[str, dict[str, dict[str, object]]]]:
    """The genome's field (or ``field``, with its own network), then every baseline of the
    experiment file, on ``seeds`` held-out seeds of ``cfg`` (which must have targets),
    drifting and evasive. Writes ``targets.csv`` (one row per episode), ``targets.md``,
    ``targets_found_<condition>.png`` and ``targets_idleness.png`` beside the runner's files and
    ``report.html``. Returns condition → controller → metric → ``describe``."""
    if cfg.targets.count == 0:
        raise ValueError("the targets experiment needs a config with targets (targets.count)")
    field = field or ControllerSpec("evolved field", "physfield", genome)
    exp = shipped("targets", cfg, [field], seeds, seed)
    results = run_experiment(exp, out, backend, progress, figure=False)
    summary = {
        condition: {
            label: {
                m: describe(np.array([ep.metrics()[m] for ep in eps])) for m in DETECTION_METRICS
            }
            for label, eps in by_label.items()
        }
        for condition, by_label in results.items()
    }
    table = _csv(results)
    md = _markdown(cfg, seeds, summary, field.label).encode()
    plot = write_tables(out, "targets", table, md)
    if plot is None:
        return summary
    figures = []
    for condition, by_label in results.items():
        found = {label: found_curves(eps) for label, eps in by_label.items()}
        figures.append(
            plot.coverage_over_time(
                found,
                out / f"targets_found_{condition}",
                f"{condition} targets, {seeds} held-out seeds, mean and 95% CI",
                ylabel="targets found (fraction)",
            )
        )
    idle = {
        label: coverage_curves(eps, "idleness_curve") for label, eps in results["drifting"].items()
    }
    figures.append(
        plot.coverage_over_time(
            idle,
            out / "targets_idleness",
            f"drifting targets, {seeds} held-out seeds, mean and 95% CI",
            ylabel="mean idleness (s)",
        )
    )
    write_results(exp, results, out, figure=False, figures=tuple(figures))
    return summary


def _csv(results: dict[str, dict[str, list[Episode]]]) -> bytes:
    header = ["condition", "controller", "seed", *DETECTION_METRICS, "idleness_mean", "ended_at"]
    rows = (
        [condition, label, ep.seed, *(ep.metrics()[m] for m in header[3:-1]), ep.ended_at]
        for condition, by_label in results.items()
        for label, episodes in by_label.items()
        for ep in episodes
    )
    return csv_bytes(header, rows)


def _markdown(
    cfg: Config,
    seeds: int,
    summary: dict[str, dict[str, dict[str, dict[str, object]]]],
    field: str,
) -> str:
    t = cfg.targets
    lines = [
        f"{t.count} targets, found with probability {t.detect_probability:g} per second in an "
        f"agent's footprint; an episode ends when all are found or after "
        f"{cfg.episode.duration:g} s. A target never found counts the end plus "
        f"{t.miss_penalty:g} s. Mean [95% CI] over {seeds} held-out seeds.",
        "",
    ]
    for condition, by_label in summary.items():
        lines += [f"### {condition} targets", ""]
        lines.append("| controller | " + " | ".join(h for _, h, _ in COLUMNS) + " |")
        lines.append("|---|" + "---|" * len(COLUMNS))
        for label, stats in by_label.items():
            cells = []
            for metric, _, digits in COLUMNS:
                cells.append(interval(stats[metric], f".{digits}f"))
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
        ours = by_label[field]["time_to_all"]
        for label, stats in by_label.items():
            if label != field:
                said = verdict(ours, stats["time_to_all"]).replace("above", "longer")
                said = said.replace("below", "shorter")
                lines.append(f"- time to find all, {field} against {label}: {said}")
        lines.append("")
    return "\n".join(lines)
