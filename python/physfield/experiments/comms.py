"""``physfield experiment comms``: coverage against radio range and message loss
(docs/comms.md). Every controller runs on the same held-out seeds with global comms and
with local comms at each range and loss, without and with agent failures: the evolved
field (trained with local comms, and with global knowledge), PherPhys, StiCo, the
correlated walk and the lawnmower with and without replanning. The experiment is a file in
the package (``files/comms.toml``: its settings are its conditions), run by the runner;
this module writes its tables and figure.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec, csv_bytes
from physfield.config import Config
from physfield.episode import NO_COMMS, Episode
from physfield.experiments.runner import (
    ExperimentProgress,
    described,
    nested,
    run_experiment,
    shipped,
    shipped_text,
    write_results,
    write_tables,
)
from physfield.stats import interval

__all__ = [
    "LOSSES",
    "RANGES",
    "CommsReport",
    "Setting",
    "run_comms",
    "settings",
]


@dataclass(frozen=True)
class Setting:
    """One comms setting: global, or local at a range (m) and loss."""

    range: float | None = None
    loss: float | None = None

    @property
    def label(self) -> str:
        if self.range is None:
            return "global"
        return f"{self.range:g} m, loss {self.loss:g}"

    @property
    def overrides(self) -> dict[str, object]:
        if self.range is None:
            return {"comms.mode": "global"}
        return {"comms.mode": "local", "comms.range": self.range, "comms.loss": self.loss}

    @classmethod
    def of(cls, overrides: dict[str, object]) -> Setting:
        """The setting a condition of the experiment file sets."""
        if overrides["comms.mode"] == "global":
            return cls()
        return cls(float(overrides["comms.range"]), float(overrides["comms.loss"]))  # type: ignore[arg-type]


# The file's settings: global, then every range × loss.
GRID = [Setting.of(o) for o in tomllib.loads(shipped_text("comms"))["conditions"].values()]
RANGES = tuple(sorted({s.range for s in GRID if s.range is not None}))
LOSSES = tuple(sorted({s.loss for s in GRID if s.loss is not None}))


def settings(cfg: Config) -> list[Setting]:
    """Global, every range × loss, and the config's own range and loss if not among them."""
    own = Setting(cfg.comms.range, cfg.comms.loss)
    return [*GRID, *([own] if own not in GRID else [])]


@dataclass(frozen=True)
class CommsReport:
    """Per condition (failures or not), setting label and controller: the coverage summary
    (``describe`` of m²) and the mean comms figures of its episodes."""

    coverage: dict[str, dict[str, dict[str, dict[str, object]]]]
    costs: dict[str, dict[str, dict[str, dict[str, float]]]]
    own: Setting


def _cell(s: dict[str, object]) -> str:
    return interval(s, ".1f")


def _above(a: dict[str, object], b: dict[str, object]) -> bool:
    """Whether a's 95% interval lies wholly above b's."""
    return float(a["ci95"][0]) > float(b["ci95"][1])  # type: ignore[index]


def run_comms(
    cfg: Config,
    fields: list[ControllerSpec],
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
    progress: ExperimentProgress | None = None,
) -> CommsReport:
    """Every controller (the evolved ``fields`` first, each with its own policy section as
    overrides) on ``seeds`` held-out seeds at every comms setting, without and with
    failures (the config's, or 2 agents in [20, 60] s). Writes ``comms.csv`` (one row per
    episode), ``comms.md`` and ``comms.png``."""
    chosen = settings(cfg)
    more = {s.label: s.overrides for s in chosen if s not in GRID}
    exp = shipped("comms", cfg, fields, seeds, seed, more=more)
    flat = run_experiment(exp, out, backend, progress, figure=False)
    results = nested(exp, flat, failures_first=True)
    coverage = described(results, lambda ep: ep.coverage_m2)
    costs = {
        c: {
            s: {
                label: {k: float(np.mean([ep.comms[k] for ep in eps])) for k in eps[0].comms}
                for label, eps in by.items()
            }
            for s, by in by_setting.items()
        }
        for c, by_setting in results.items()
    }
    report = CommsReport(coverage, costs, Setting(cfg.comms.range, cfg.comms.loss))
    table = _csv(results, {s.label: s for s in chosen})
    md = markdown(report, cfg, seeds, [f.label for f in fields]).encode()
    plot = write_tables(out, "comms", table, md)
    if plot is None:
        return report
    png = plot.comms_figure(
        report.coverage, RANGES, LOSSES, lambda r, loss: Setting(r, loss).label, out / "comms"
    )
    write_results(exp, flat, out, figure=False, figures=(png,))
    return report


def _csv(
    results: dict[str, dict[str, dict[str, list[Episode]]]], by_label: dict[str, Setting]
) -> bytes:
    keys = list(NO_COMMS)
    header = ["condition", "comms", "range", "loss", "controller", "seed", "coverage_m2", *keys]
    rows = (
        [
            condition,
            label,
            by_label[label].range or "",
            by_label[label].loss if by_label[label].loss is not None else "",
            controller,
            ep.seed,
            ep.coverage_m2,
            *(ep.comms[k] for k in keys),
        ]
        for condition, by_setting in results.items()
        for label, by in by_setting.items()
        for controller, episodes in by.items()
        for ep in episodes
    )
    return csv_bytes(header, rows)


def markdown(report: CommsReport, cfg: Config, seeds: int, fields: list[str]) -> str:
    """The report: coverage per loss against range, the headline comparisons at the
    config's own setting, and what the messages cost there."""
    own = report.own.label
    lines = [
        f"Coverage (m², mean [95% CI], n = {seeds} held-out seeds) in {cfg.episode.duration:g} s, "
        f"{cfg.agents.count} agents, exchanges every {cfg.comms.interval:g} s.",
        "",
    ]
    for condition, by_setting in report.coverage.items():
        lines += [f"**{condition}**", ""]
        for loss in LOSSES:
            heads = ["global", *(f"{r:g} m" for r in RANGES)]
            cols = ["global", *(Setting(r, loss).label for r in RANGES)]
            lines += [
                f"loss {loss:g}:",
                "",
                "| controller | " + " | ".join(heads) + " |",
                "|---|" + "---|" * len(heads),
            ]
            for label in by_setting["global"]:
                cells = [_cell(by_setting[c][label]) for c in cols]
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
            lines.append("")
        if report.own not in [Setting(r, loss) for r in RANGES for loss in LOSSES]:
            lines += [f"at {own}:", "", "| controller | coverage m² |", "|---|---|"]
            lines += [f"| {label} | {_cell(s)} |" for label, s in by_setting[own].items()]
            lines.append("")
    lines += _headline(report, fields)
    lines += ["", f"What the messages cost at {own} (no failures; means per episode):", ""]
    lines += [
        "| controller | messages | kB sent | belief staleness (s) | known | redundant m² |",
        "|---|---|---|---|---|---|",
    ]
    first = next(iter(report.costs))
    for label, c in report.costs[first][own].items():
        lines.append(
            f"| {label} | {c['messages']:.0f} | {c['message_bytes'] / 1e3:.0f} | "
            f"{c['belief_staleness']:.2f} | {c['belief_known']:.2f} | "
            f"{c['stale_redundant_m2']:.1f} |"
        )
    return "\n".join(lines).rstrip() + "\n"


def _headline(report: CommsReport, fields: list[str]) -> list[str]:
    """The field at the config's own setting against its global self and the baselines,
    and, per loss, the shortest range from which it beats the walk at every longer one."""
    own = report.own.label
    conditions = list(report.coverage)
    plain, failing = report.coverage[conditions[0]], report.coverage[conditions[-1]]
    lines = [f"At {own}:", ""]
    for field in fields:
        local, glob = plain[own][field], plain["global"][field]
        kept = float(local["mean"]) / float(glob["mean"])
        above = {b: _above(local, plain[own][b]) for b in ("pherphys", "correlated-walk")}
        said = "; ".join(f"{'above' if a else 'not above'} {b} (CIs)" for b, a in above.items())
        lines.append(
            f"- {field}: {_cell(local)}, {kept:.1%} of its {_cell(glob)} with global comms; {said}."
        )

    def change(label: str) -> float:
        return float(plain[own][label]["mean"]) / float(plain["global"][label]["mean"]) - 1

    changes = ", ".join(f"{label} {change(label):+.1%}" for label in plain["global"])
    lines.append(f"- Change from global comms to {own}: {changes}.")
    for field in fields:
        f, lm = failing[own][field], failing[own]["lawnmower (replan)"]
        verdict = "above" if _above(f, lm) else "below" if _above(lm, f) else "overlapping"
        lines.append(
            f"- {conditions[-1]}: {field} {_cell(f)} against the replanning lawnmower "
            f"{_cell(lm)} ({verdict})."
        )
    for field in fields:
        for loss in LOSSES:
            at = [plain[Setting(r, loss).label] for r in RANGES]
            wins = [_above(s[field], s["correlated-walk"]) for s in at]
            from_range = next((RANGES[i] for i in range(len(RANGES)) if all(wins[i:])), None)
            said = "at no range" if from_range is None else f"from {from_range:g} m on"
            lines.append(f"- {field}, loss {loss:g}: beats the walk (CIs apart) {said}.")
    return lines
