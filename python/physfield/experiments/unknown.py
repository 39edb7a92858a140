"""``physfield experiment unknown``: every controller on the same held-out maps (or floor
plans), known in advance and sensed in flight, without and with agents failing. The
experiment is a file in the package (``files/unknown.toml``), run by the runner; this
module writes its table (coverage, time to 90%, obstacle contacts per agent-minute and the
known fraction, known against sensed, and the planners' replans) and its figure: the
coverage each controller loses when the map becomes unknown, seed by seed on the same
maps (docs/maps.md#unknown-maps)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec, csv_bytes
from physfield.config import Config
from physfield.episode import Episode
from physfield.experiments.runner import (
    Experiment,
    ExperimentProgress,
    nested,
    run_experiment,
    shipped,
    summaries,
    write_results,
    write_tables,
)
from physfield.stats import describe, interval, verdict

__all__ = ["has_obstacles", "run_unknown"]

#: Per-episode measures of the table: metric, heading, decimals.
MEASURES = (
    ("coverage_fraction", "coverage", 3),
    ("time_to_90", "t90 (s)", 1),
    ("obstacle_contacts", "contacts per agent-minute", 2),
    ("known_fraction", "known fraction", 2),
)

#: Condition → failure condition → controller → measure → ``describe``.
Summary = dict[str, dict[str, dict[str, dict[str, dict[str, object]]]]]


def has_obstacles(cfg: Config) -> bool:
    """Whether ``cfg``'s world has obstacles to know or sense: fixed, random or rooms."""
    a = cfg.area
    return bool(a.obstacles) or a.random_obstacles is not None or a.random_rooms is not None


def run_unknown(
    cfg: Config,
    field: ControllerSpec,
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
    progress: ExperimentProgress | None = None,
) -> Summary:
    """``field`` (the evolved field, with its network, labelled ``"evolved field"`` as the
    file's verdicts expect), then every baseline of the
    experiment file, on ``seeds`` held-out seeds of ``cfg`` (which must have obstacles),
    known and sensed, without and with failures. Writes ``unknown.csv`` (one row per
    episode), ``unknown.md`` and ``unknown.png`` beside the runner's files and
    ``report.html``. Returns condition → failure condition → controller → measure →
    ``describe`` (a time to 90% over the episodes that reached it)."""
    if not has_obstacles(cfg):
        raise ValueError(
            "the unknown experiment needs obstacles: area.obstacles, random_obstacles or "
            "random_rooms"
        )
    exp = shipped("unknown", cfg, [field], seeds, seed)
    flat = run_experiment(exp, out, backend, progress, figure=False)
    results = nested(exp, flat)
    summary = _summary(exp, flat)
    lost = _lost(results)
    table = _csv(results)
    md = _markdown(cfg, seeds, summary, lost, field.label).encode()
    plot = write_tables(out, "unknown", table, md)
    if plot is None:
        return summary
    figure = plot.grouped_fractions(
        {"coverage lost when the map is unknown": lost},
        out / "unknown",
        f"known minus sensed, {seeds} held-out seeds, mean and 95% CI",
        xlabel="coverage lost (points of the coverable area)",
        bounded=False,
    )
    write_results(exp, flat, out, figure=False, figures=(figure,))
    return summary


def _summary(exp: Experiment, flat: dict[str, dict[str, list[Episode]]]) -> Summary:
    """The runner's ``summaries`` (of the episodes that reached each measure), by the
    file's condition, then the failure condition, then controller and measure."""
    stats = summaries(exp, flat)
    out: Summary = {}
    for name, by_label in flat.items():
        condition, failing = exp.parts[name]
        out.setdefault(condition, {})[failing] = {
            label: {m: stats[m][name][label] for m in exp.measures} for label in by_label
        }
    return out


def _lost(
    results: dict[str, dict[str, dict[str, list[Episode]]]],
) -> dict[str, dict[str, dict[str, object]]]:
    """Failure condition → controller → ``describe`` of known minus sensed coverage, in
    points, paired seed by seed (the same maps)."""
    known, sensed = results["known"], results["sensed"]
    return {
        failing: {
            label: describe(
                100.0
                * np.array(
                    [
                        k.coverage_fraction - s.coverage_fraction
                        for k, s in zip(eps, sensed[failing][label], strict=True)
                    ]
                )
            )
            for label, eps in by_label.items()
        }
        for failing, by_label in known.items()
    }


def _csv(results: dict[str, dict[str, dict[str, list[Episode]]]]) -> bytes:
    measures = [*(m for m, _, _ in MEASURES), "replans"]
    rows = (
        [condition, failing, label, ep.seed, *(ep.metrics()[m] for m in measures)]
        for condition, by_failing in results.items()
        for failing, by_label in by_failing.items()
        for label, episodes in by_label.items()
        for ep in episodes
    )
    return csv_bytes(["condition", "failures", "controller", "seed", *measures], rows)


def _cell(s: dict[str, object], digits: int) -> str:
    if not s["n"]:
        return "never"
    return interval(s, f".{digits}f")


def _markdown(
    cfg: Config,
    seeds: int,
    summary: Summary,
    lost: dict[str, dict[str, dict[str, object]]],
    field: str,
) -> str:
    lines = [
        f"{seeds} held-out seeds of {cfg.episode.duration:g} s, each map known in advance and "
        f"sensed in flight (within {cfg.sensing.range:g} m, in line of sight). Mean [95% CI]; "
        "a time to 90% over the episodes that reached it.",
        "",
    ]
    known, sensed = summary["known"], summary["sensed"]
    for failing in known:
        lines += [f"### {failing}", ""]
        heads = [f"{h}, known | {h}, sensed" for _, h, _ in MEASURES[:3]]
        lines.append(
            "| controller | "
            + " | ".join(heads)
            + " | coverage lost (points) | known fraction, sensed | replans, sensed |"
        )
        lines.append("|---|" + "---|" * (2 * 3 + 3))
        for label in known[failing]:
            k, s = known[failing][label], sensed[failing][label]
            cells = [f"{_cell(k[m], d)} | {_cell(s[m], d)}" for m, _, d in MEASURES[:3]]
            cells += [
                _cell(lost[failing][label], 1),
                _cell(s["known_fraction"], 2),
                _cell(s["replans"], 1),
            ]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
        ours = sensed[failing][field]["coverage_fraction"]
        for label, stats in sensed[failing].items():
            if label != field:
                said = verdict(ours, stats["coverage_fraction"])
                lines.append(f"- sensed coverage, {field} against {label}: {said}")
        lines.append("")
    return "\n".join(lines)
