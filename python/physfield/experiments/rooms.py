"""``physfield experiment rooms``: every controller on held-out floor plans and on the
shipped office, without and with agent failures: the evolved field against the hand-set
``coverage-field`` in both distance modes, ``frontier``, PherPhys, StiCo, the correlated
walk and the lawnmower with and without replanning; and a gallery of test plans with the
evolved team's paths.

Episode seeds are plan seeds (``area.random_rooms``), so held-out seeds are held-out plans:
they come from their own stream, never from the ones evolution used. The office is the
same world (field, agents, policy, episode) on the office's map. The experiment is a file
in the package (``files/rooms.toml``), run by the runner; this module writes its tables,
figure and gallery.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec, csv_bytes
from physfield.config import Config
from physfield.episode import Episode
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
from physfield.stats import interval, verdict

__all__ = ["PHERPHYS_OWN", "RoomsReport", "run_rooms"]

GALLERY = 6

# PherPhys at its own best on floor plans (a sweep on tuning seeds, docs/maps.md): the
# border ring every metre at weight 100, as the experiment file runs it. At the rooms
# world's field settings (a ring every 0.5 m at weight 0) it covers a third less.
PHERPHYS_OWN = next(
    tuple(c["set"].items())
    for c in tomllib.loads(shipped_text("rooms"))["controllers"]
    if isinstance(c, dict) and c["label"] == "pherphys"
)


@dataclass(frozen=True)
class RoomsReport:
    """Coverage fractions (``describe``) per world, condition and controller."""

    fractions: dict[str, dict[str, dict[str, dict[str, object]]]]


def _cell(s: dict[str, object]) -> str:
    return interval(s, ".3f")


def run_rooms(
    cfg: Config,
    genome: np.ndarray,
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
    office: bool = True,
    progress: ExperimentProgress | None = None,
) -> RoomsReport:
    """The genome's field, then every controller of the experiment file, on ``seeds``
    held-out plans of ``cfg`` (which must draw floor plans) and, with ``office``, on the
    office, each without and with failures (the config's, or 2 agents in [20, 60] s).
    Writes ``rooms.csv`` (one row per episode), ``rooms.md``, ``rooms.png`` and
    ``rooms_gallery.png``."""
    if cfg.area.random_rooms is None:
        raise ValueError("the rooms experiment needs a config with area.random_rooms")
    field = ControllerSpec("evolved field", "physfield", genome)
    exp = shipped("rooms", cfg, [field], seeds, seed, drop=() if office else ("office",))
    flat = run_experiment(exp, out, backend, progress, figure=False)
    results = nested(exp, flat)
    fractions = described(results, lambda ep: ep.coverage_fraction)
    table = _csv(results)
    md = _markdown(cfg, seeds, fractions).encode()
    plot = write_tables(out, "rooms", table, md)
    if plot is None:
        return RoomsReport(fractions)
    figure = plot.grouped_fractions(
        fractions, out / "rooms", f"{seeds} held-out seeds, mean and 95% CI"
    )
    plans = results["floor plans"]["no failures"]["evolved field"][:GALLERY]
    gallery = plot.map_gallery(plans, out / "rooms_gallery")
    write_results(exp, flat, out, figure=False, figures=(figure, gallery))
    return RoomsReport(fractions)


def _csv(results: dict[str, dict[str, dict[str, list[Episode]]]]) -> bytes:
    header = ["world", "condition", "controller", "seed", "coverage_m2", "coverage_fraction"]
    rows = (
        [world, condition, label, ep.seed, ep.coverage_m2, ep.coverage_fraction, ep.time_to(0.9)]
        for world, by_condition in results.items()
        for condition, by_label in by_condition.items()
        for label, episodes in by_label.items()
        for ep in episodes
    )
    return csv_bytes([*header, "time_to_90"], rows)


def _markdown(
    cfg: Config, seeds: int, fractions: dict[str, dict[str, dict[str, dict[str, object]]]]
) -> str:
    lines = [
        f"Fraction of the coverable area covered in {cfg.episode.duration:g} s (mean [95% CI], "
        f"{seeds} held-out seeds: floor plans never seen in training, and the office).",
        "",
    ]
    for world, by_condition in fractions.items():
        names = list(by_condition)
        lines += [
            f"**{world}**",
            "",
            "| controller | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names),
        ]
        for label in by_condition[names[0]]:
            lines.append(
                f"| {label} | " + " | ".join(_cell(by_condition[n][label]) for n in names) + " |"
            )
        lines.append("")
        for name in names:
            field = by_condition[name]["evolved field"]
            against = [
                f"{label}: {verdict(field, s)}"
                for label, s in by_condition[name].items()
                if label != "evolved field"
            ]
            lines.append(f"Evolved field, {world}, {name}: " + "; ".join(against) + ".")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
