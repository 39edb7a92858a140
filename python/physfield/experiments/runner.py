"""Experiments as data (``physfield experiment run FILE.toml``, docs/experiments.md): a TOML
file names a base world, conditions (named override sets) and a sweep (a grid of keys ×
values), the controllers, the seed count and stream, the duration and the measures. One
runner runs every condition × controller on the same held-out seeds and writes
``results.csv`` (a row per condition × controller), ``episodes.csv`` (a row per episode),
``results.md``, ``results.png`` and ``report.html``, each atomically, after every condition,
so Ctrl-C keeps the conditions done.

The shipped experiments (failures, maps, rooms, comms) are experiment files in the package
(``experiments/files/``), read by ``shipped`` (in ``loading``, with every experiment file)
on the caller's base and genomes and run here;
each then writes its own tables and figures from the results.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from physfield import report
from physfield.backend import Backend
from physfield.compare import (
    compare,
    csv_bytes,
    metrics_of,
)
from physfield.episode import Episode, atomic_write
from physfield.experiments.loading import (
    Experiment,
    every_baseline,
    failure_conditions,
    load_experiment,
    shipped,
    shipped_text,
)
from physfield.stats import describe, interval, verdict

__all__ = [
    "Experiment",
    "ExperimentProgress",
    "described",
    "every_baseline",
    "failure_conditions",
    "load_experiment",
    "nested",
    "run_experiment",
    "shipped",
    "shipped_text",
    "write_tables",
]


def write_tables(out: Path, name: str, table: bytes, markdown: str | bytes) -> ModuleType | None:
    """A shipped experiment's ``NAME.csv`` and ``NAME.md`` into ``out``, each atomically;
    the plot module its figures are drawn with, or None without the ``plot`` extra."""
    md = markdown.encode() if isinstance(markdown, str) else markdown
    atomic_write(out / f"{name}.csv", lambda f: f.write(table))
    atomic_write(out / f"{name}.md", lambda f: f.write(md))
    try:
        from physfield import plot
    except ImportError:
        return None
    return plot


#: Told, after every episode, the condition's place and name, the episodes done, and all.
ExperimentProgress = Callable[[int, str, int, int], None]


def run_experiment(
    exp: Experiment,
    out: Path,
    backend: Backend | None = None,
    progress: ExperimentProgress | None = None,
    figure: bool = True,
) -> dict[str, dict[str, list[Episode]]]:
    """Every condition × controller on the experiment's seeds; the files are written again
    after each condition, so an interrupted run keeps what it finished (the figure, with
    ``figure``, once all are done)."""
    results: dict[str, dict[str, list[Episode]]] = {}
    out.mkdir(parents=True, exist_ok=True)
    per_condition = len(exp.controllers) * len(exp.seeds)
    total = len(exp.conditions) * per_condition
    for k, (name, cfg) in enumerate(exp.configs.items()):

        def episodes(done: int, k: int = k, name: str = name) -> None:
            if progress is not None:
                progress(k, name, k * per_condition + done, total)

        results[name] = compare(cfg, exp.controllers, exp.seeds, backend, episodes)
        write_results(exp, results, out, figure=figure and len(results) == len(exp.configs))
    return results


def nested(
    exp: Experiment, results: dict[str, dict[str, list[Episode]]], failures_first: bool = False
) -> dict[str, dict[str, dict[str, list[Episode]]]]:
    """A ``with_failures`` experiment's results by the file's condition, then the failure
    condition (or the other way round, ``failures_first``), in the order they ran."""
    out: dict[str, dict[str, dict[str, list[Episode]]]] = {}
    for name, by_label in results.items():
        condition, failing = exp.parts[name]
        outer, inner = (failing, condition) if failures_first else (condition, failing)
        out.setdefault(outer, {})[inner] = by_label
    return out


def described(
    results: dict[str, dict[str, dict[str, list[Episode]]]], value: Callable[[Episode], float]
) -> dict[str, dict[str, dict[str, dict[str, Any]]]]:
    """``describe`` of ``value`` over each controller's episodes of ``nested`` results."""
    return {
        outer: {
            inner: {
                label: describe(np.array([value(ep) for ep in eps])) for label, eps in by.items()
            }
            for inner, by in by_inner.items()
        }
        for outer, by_inner in results.items()
    }


def summaries(
    exp: Experiment, results: dict[str, dict[str, list[Episode]]]
) -> dict[str, dict[str, dict[str, dict[str, Any]]]]:
    """Measure → condition → controller → ``describe`` of the episodes that reached it
    (a time to 90% is NaN where never reached)."""
    out: dict[str, dict[str, dict[str, dict[str, Any]]]] = {}
    for measure in exp.measures:
        out[measure] = {}
        for name, by_label in results.items():
            out[measure][name] = {}
            for label, episodes in by_label.items():
                values = np.array([ep.metrics()[measure] for ep in episodes])
                finite = values[np.isfinite(values)]
                stats = describe(finite) if len(finite) else {"n": 0, "mean": math.nan}
                stats.setdefault("ci95", [math.nan, math.nan])
                out[measure][name][label] = {**stats, "of": len(values)}
    return out


def write_results(
    exp: Experiment,
    results: dict[str, dict[str, list[Episode]]],
    out: Path,
    figure: bool = True,
    figures: tuple[Path, ...] = (),
) -> list[Path]:
    """results.csv, episodes.csv, results.md, results.png (with ``figure`` and the plot
    extra) and report.html, which shows that figure or ``figures``."""
    stats = summaries(exp, results)
    header = ["condition", "overrides", "controller", "n"]
    for m in exp.measures:
        header += [f"{m}_mean", f"{m}_ci_lo", f"{m}_ci_hi", f"{m}_reached"]
    rows = []
    for name, by_label in results.items():
        for label in by_label:
            row: list[object] = [name, json.dumps(exp.conditions[name]), label, len(exp.seeds)]
            for m in exp.measures:
                s = stats[m][name][label]
                row += [float(s["mean"]), float(s["ci95"][0]), float(s["ci95"][1]), s["n"]]
            rows.append(row)
    every = [ep for by_label in results.values() for eps in by_label.values() for ep in eps]
    metrics = metrics_of({"every episode": every}, comms=True)
    metrics += tuple(m for m in exp.measures if m not in metrics)
    episodes = (
        [name, label, ep.seed, *(ep.metrics()[m] for m in metrics)]
        for name, by_label in results.items()
        for label, eps in by_label.items()
        for ep in eps
    )
    files = {
        "results.csv": csv_bytes(header, rows),
        "episodes.csv": csv_bytes(["condition", "controller", "seed", *metrics], episodes),
        "results.md": markdown(exp, stats).encode(),
    }
    for file, content in files.items():
        atomic_write(out / file, lambda f, content=content: f.write(content))
    written = [out / file for file in files]
    png = None
    try:
        from physfield import plot
    except ImportError:
        figure = False
    if figure:
        first = exp.measures[0]
        png = plot.grouped_fractions(
            {first: stats[first]},
            out / "results",
            f"{len(exp.seeds)} held-out seeds, mean and 95% CI",
            xlabel=first.replace("_", " "),
            bounded=first == "coverage_fraction",
        )
        written.append(png)
    pngs = (png,) if png is not None else figures
    written.append(write_report(exp, stats, pngs, out / "report.html"))
    return written


def write_report(
    exp: Experiment,
    stats: dict[str, dict[str, dict[str, dict[str, Any]]]],
    pngs: tuple[Path, ...],
    path: Path,
) -> Path:
    """report.html: the tables and comparisons of results.md, the figure, the experiment
    file, the base config and the command, in one page."""
    parts: list[report.Part] = []
    for name in next(iter(stats.values())):
        rows = [
            [label, *(_cell(stats[m][name][label]) for m in exp.measures)]
            for label in stats[exp.measures[0]][name]
        ]
        body = report.table(["controller", *exp.measures], rows)
        body += "".join(f"<p>{html.escape(line)}</p>" for line in _verdicts(exp, stats, name))
        parts.append((name, body))
    for png in pngs:
        title = "Figure" if len(pngs) == 1 else f"Figure: {png.stem.replace('_', ' ')}"
        parts.append((title, report.figure(png, png.stem.replace("_", " "))))
    parts.append((f"The experiment file, {exp.path.name}", report.preformatted(exp.text)))
    parts.append(("Its base config", report.preformatted(exp.base.to_toml())))
    command = exp.command or f"physfield experiment run {exp.path}"
    parts.append(("Command", report.preformatted(command)))
    title = f"{exp.path.name}: {len(exp.seeds)} held-out seeds, mean [95% CI]"
    return report.write_page(path, title, parts)


def _cell(s: dict[str, Any]) -> str:
    if s["n"] == 0:
        return "never"
    text = interval(s, ".3g")
    return text if s["n"] == s["of"] else f"{text} ({s['n']}/{s['of']})"


def markdown(exp: Experiment, stats: dict[str, dict[str, dict[str, dict[str, Any]]]]) -> str:
    """A table per condition (controllers × measures, mean [95% CI]), then each controller
    against ``against`` where the file names one."""
    lines = [
        f"{exp.path.name}: {len(exp.seeds)} held-out seeds per controller and condition, "
        "mean [95% CI]; (k/n) where only k of n episodes reached a time.",
        "",
    ]
    for name in next(iter(stats.values())):
        lines += [f"**{name}**", "", "| controller | " + " | ".join(exp.measures) + " |"]
        lines.append("|" + "---|" * (len(exp.measures) + 1))
        for label in stats[exp.measures[0]][name]:
            cells = [_cell(stats[m][name][label]) for m in exp.measures]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
        for line in _verdicts(exp, stats, name):
            lines += [line, ""]
    return "\n".join(lines)


def _verdicts(
    exp: Experiment, stats: dict[str, dict[str, dict[str, dict[str, Any]]]], name: str
) -> list[str]:
    """Each controller against ``against`` in condition ``name``, a line per measure."""
    if exp.against is None:
        return []
    lines = []
    for m in exp.measures:
        ref = stats[m][name][exp.against]
        verdicts = [
            f"{label}: {verdict(s, ref)}"
            for label, s in stats[m][name].items()
            if label != exp.against and s["n"] > 1 and ref["n"] > 1
        ]
        if verdicts:
            lines.append(f"Against {exp.against}, {m}: " + "; ".join(verdicts) + ".")
    return lines
