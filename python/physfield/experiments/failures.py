"""``physfield experiment failures``: every controller with and without agents failing
mid-episode, on the same held-out seeds. The experiment is a file in the package
(``files/failures.toml``), run by the runner; this module writes its tables and figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec, csv_bytes
from physfield.config import Config
from physfield.episode import coverage_curves
from physfield.experiments.runner import (
    ExperimentProgress,
    nested,
    run_experiment,
    shipped,
    write_results,
    write_tables,
)
from physfield.stats import describe, interval

__all__ = ["run_failures"]


def run_failures(
    cfg: Config,
    genome: np.ndarray,
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
    progress: ExperimentProgress | None = None,
) -> dict[str, dict[str, dict[str, object]]]:
    """Every controller (the genome's field first) on the same fresh seeds, without and
    with agent failures (the config's, or 2 agents in [20, 60] s when it has none).
    Writes ``failures.csv`` (one row per episode), ``failures.md`` (mean coverage, 95% CI,
    t50, t90) and ``failures_coverage.png``/``.svg`` (with failures, failure times ticked),
    beside the runner's files and ``report.html``."""
    field = ControllerSpec("evolved field", "physfield", genome)
    exp = shipped("failures", cfg, [field], seeds, seed)
    flat = run_experiment(exp, out, backend, progress, figure=False)
    results = nested(exp, flat)["base"]
    with_failures = list(exp.configs.values())[1]

    header = ["condition", "controller", "seed", "coverage_m2", "time_to_50", "time_to_90"]
    rows = []
    summary: dict[str, dict[str, dict[str, object]]] = {}
    for condition, by_label in results.items():
        summary[condition] = {}
        for label, episodes in by_label.items():
            for ep in episodes:
                m = ep.metrics()
                rows.append([condition, label, ep.seed, *(m[k] for k in header[3:])])
            summary[condition][label] = {
                **describe(np.array([ep.coverage_m2 for ep in episodes])),
                "time_to_50": _mean_reached([ep.time_to(0.5) for ep in episodes]),
                "time_to_90": _mean_reached([ep.time_to(0.9) for ep in episodes]),
            }
    names = list(results)
    header_md = (
        "| controller | "
        + " | ".join(f"{c}: coverage m² [95% CI] | t50 | t90" for c in names)
        + " |"
    )
    lines = [header_md, "|---|" + "---|---|---|" * len(names)]
    for label in results[names[0]]:
        cells = []
        for c in names:
            s = summary[c][label]
            cells += [interval(s, ".1f"), str(s["time_to_50"]), str(s["time_to_90"])]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    md = ("\n".join(lines) + "\n").encode()
    table = csv_bytes(header, rows)
    plot = write_tables(out, "failures", table, md)
    if plot is None:
        return summary
    failing = results[names[1]]
    curves = {label: coverage_curves(eps) for label, eps in failing.items()}
    times = np.concatenate([e.failure_times for e in failing["evolved field"]])
    png = plot.coverage_over_time(
        curves,
        out / "failures_coverage",
        f"{names[1]}, {seeds} seeds, mean and 95% CI",
        failures=times,
        window=tuple(with_failures.agents.failure_window),  # type: ignore[arg-type]
    )
    write_results(exp, flat, out, figure=False, figures=(png,))
    return summary


def _mean_reached(times: list[float]) -> str:
    """Mean time to a coverage mark over the episodes that reached it ("never" if none)."""
    reached = [t for t in times if np.isfinite(t)]
    if not reached:
        return "never"
    text = f"{np.mean(reached):.1f} s"
    return text if len(reached) == len(times) else f"{text} ({len(reached)}/{len(times)})"
