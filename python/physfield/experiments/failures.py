"""``physfield experiment failures``: every controller with and without agents failing
mid-episode, on the same held-out seeds."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from physfield import streams
from physfield.backend import Backend
from physfield.config import Config
from physfield.episode import atomic_write
from physfield.stats import describe

__all__ = ["FAILURE_KINDS", "failure_conditions", "run_failures"]

# The baselines beside the evolved field, in the table's order (a controller that replans
# runs with and without replanning: `compare.baseline_specs`).
FAILURE_KINDS = (
    "coverage-field",
    "correlated-walk",
    "pherphys",
    "stico",
    "repulsive",
    "random-walk",
    "static-field",
    "lawnmower",
)


def failure_conditions(cfg: Config) -> dict[str, Config]:
    """``cfg`` without failures, and with them: its own, or 2 agents in [20, 60] s when it
    has none; keyed by how they read in a report."""
    with_failures = cfg
    if cfg.agents.failures == 0:
        with_failures = cfg.with_overrides(
            {"agents.failures": 2, "agents.failure_window": [20, 60]}
        )
    return {
        "no failures": with_failures.with_overrides({"agents.failures": 0}),
        f"{with_failures.agents.failures} of {cfg.agents.count} agents fail": with_failures,
    }


def run_failures(
    cfg: Config,
    genome: np.ndarray,
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
) -> dict[str, dict[str, dict[str, object]]]:
    """Every controller (the genome's field first) on the same fresh seeds, without and
    with agent failures (the config's, or 2 agents in [20, 60] s when it has none).
    Writes ``failures.csv`` (one row per episode), ``failures.md`` (mean coverage, 95% CI,
    t50, t90) and ``failures_coverage.png``/``.svg`` (with failures, failure times ticked)."""
    from physfield.compare import ControllerSpec, baseline_specs, compare

    conditions = failure_conditions(cfg)
    with_failures = list(conditions.values())[1]
    specs = [ControllerSpec("evolved field", "physfield", genome)]
    specs += baseline_specs(FAILURE_KINDS)
    test = [int(s) for s in streams.seeds(seed, streams.FAILURES, seeds)]
    results = {name: compare(c, specs, test, backend) for name, c in conditions.items()}

    out.mkdir(parents=True, exist_ok=True)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["condition", "controller", "seed", "coverage_m2", "time_to_50", "time_to_90"])
    summary: dict[str, dict[str, dict[str, object]]] = {}
    for condition, by_label in results.items():
        summary[condition] = {}
        for label, episodes in by_label.items():
            for ep in episodes:
                m = ep.metrics()
                row = [
                    condition,
                    label,
                    ep.seed,
                    m["coverage_m2"],
                    m["time_to_50"],
                    m["time_to_90"],
                ]
                writer.writerow([repr(v) if isinstance(v, float) else v for v in row])
            summary[condition][label] = {
                **describe(np.array([ep.coverage_m2 for ep in episodes])),
                "time_to_50": _mean_reached([ep.time_to(0.5) for ep in episodes]),
                "time_to_90": _mean_reached([ep.time_to(0.9) for ep in episodes]),
            }
    names = list(results)
    header = (
        "| controller | "
        + " | ".join(f"{c}: coverage m² [95% CI] | t50 | t90" for c in names)
        + " |"
    )
    lines = [header, "|---|" + "---|---|---|" * len(names)]
    for label in results[names[0]]:
        cells = []
        for c in names:
            s = summary[c][label]
            lo, hi = s["ci95"]  # type: ignore[misc]
            cells += [
                f"{s['mean']:.1f} [{lo:.1f}, {hi:.1f}]",
                str(s["time_to_50"]),
                str(s["time_to_90"]),
            ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    md = ("\n".join(lines) + "\n").encode()
    csv_bytes = text.getvalue().encode()
    atomic_write(out / "failures.csv", lambda f: f.write(csv_bytes))
    atomic_write(out / "failures.md", lambda f: f.write(md))
    try:
        from physfield import plot
    except ImportError:
        return summary
    failing = results[names[1]]
    curves = {
        label: (eps[0].times, np.array([e.coverage_curve for e in eps]))
        for label, eps in failing.items()
    }
    times = np.concatenate([e.failure_times for e in failing["evolved field"]])
    plot.coverage_over_time(
        curves,
        out / "failures_coverage",
        f"{names[1]}, {seeds} seeds, mean and 95% CI",
        failures=times,
        window=tuple(with_failures.agents.failure_window),  # type: ignore[arg-type]
    )
    return summary


def _mean_reached(times: list[float]) -> str:
    """Mean time to a coverage mark over the episodes that reached it ("never" if none)."""
    reached = [t for t in times if np.isfinite(t)]
    if not reached:
        return "never"
    text = f"{np.mean(reached):.1f} s"
    return text if len(reached) == len(times) else f"{text} ({len(reached)}/{len(times)})"
