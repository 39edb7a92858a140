"""``physfield experiment maps``: every controller on held-out random maps, sparse and
dense, without and with agent failures; the evolved field's generalization gap (its
training maps against maps it never saw); and a gallery of test maps.

Episode seeds are map seeds (``area.random_obstacles``), so held-out seeds are held-out
maps: the test seeds come from their own stream, never from the ones evolution used. The
experiment is a file in the package (``files/maps.toml``), run by the runner; this module
adds the gap and writes its tables and gallery.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec, compare, csv_bytes
from physfield.config import Config
from physfield.episode import Episode
from physfield.experiments.runner import (
    ExperimentProgress,
    nested,
    run_experiment,
    shipped,
    write_results,
    write_tables,
)
from physfield.stats import describe, interval

__all__ = ["DENSE", "MapsReport", "run_maps", "training_seeds"]

# A map with this many random obstacles or more is dense (1–2 sparse, 3–4 dense).
DENSE = 3
GALLERY = 6


@dataclass(frozen=True)
class MapsReport:
    """Coverage fractions per condition and controller: all maps, sparse and dense."""

    fractions: dict[str, dict[str, dict[str, dict[str, object]]]]
    # The evolved field's mean fraction on its training maps and on the test maps.
    gap: tuple[dict[str, object], dict[str, object]] | None


def training_seeds(cfg: Config, count: int) -> list[int]:
    """The maps evolution trained on last: the episode seeds of its final generations,
    newest first, ``count`` of them (fewer if the run had fewer)."""
    from physfield.evolve import generation_seeds

    e = cfg.evolution
    seeds: list[int] = []
    for g in reversed(range(e.generations)):
        seeds += [int(s) for s in generation_seeds(e.seed, g, e.episodes_per_eval)]
        if len(seeds) >= count:
            break
    return seeds[:count]


def _random_count(cfg: Config, ep: Episode) -> int:
    return len(ep.obstacles) - len(cfg.area.obstacles)


def _summaries(cfg: Config, episodes: list[Episode]) -> dict[str, dict[str, object]]:
    fractions = np.array([ep.coverage_fraction for ep in episodes])
    counts = np.array([_random_count(cfg, ep) for ep in episodes])
    parts = {
        "all": fractions,
        "sparse": fractions[counts < DENSE],
        "dense": fractions[counts >= DENSE],
    }
    return {
        name: describe(values) if len(values) >= 2 else {"n": len(values)}
        for name, values in parts.items()
    }


def _cell(s: dict[str, object]) -> str:
    if "mean" not in s:
        return f"n = {s['n']}"
    return f"{interval(s, '.3f')} (n = {s['n']})"


def run_maps(
    cfg: Config,
    genome: np.ndarray,
    seeds: int,
    out: Path,
    seed: int = 0,
    backend: Backend | None = None,
    train: list[int] | None = None,
    others: list[ControllerSpec] | None = None,
    progress: ExperimentProgress | None = None,
) -> MapsReport:
    """Every controller (the genome's field first, then ``others``, say the field of a
    genome evolved without maps, with its own policy section as overrides) on ``seeds``
    held-out maps of ``cfg`` (which must draw random obstacles), without and with failures
    (the config's, or 2 agents in [20, 60] s). With ``train`` (the seeds evolution used)
    the field also runs on those maps, for the generalization gap. Writes ``maps.csv``
    (one row per episode), ``maps.md`` and ``maps_gallery.png``."""
    if cfg.area.random_obstacles is None:
        raise ValueError("the maps experiment needs a config with area.random_obstacles")
    fields = [ControllerSpec("evolved field", "physfield", genome), *(others or [])]
    exp = shipped("maps", cfg, fields, seeds, seed)
    flat = run_experiment(exp, out, backend, progress, figure=False)
    results = nested(exp, flat)["base"]
    fractions = {
        name: {label: _summaries(cfg, eps) for label, eps in by_label.items()}
        for name, by_label in results.items()
    }
    gap = None
    if train:
        plain = next(iter(exp.configs.values()))
        trained = compare(plain, fields[:1], train, backend)["evolved field"]
        held_out = results["no failures"]["evolved field"]
        gap = tuple(
            describe(np.array([ep.coverage_fraction for ep in eps])) for eps in (trained, held_out)
        )

    header = [
        "condition",
        "controller",
        "seed",
        "obstacles",
        "coverage_m2",
        "coverage_fraction",
        "time_to_90",
    ]
    rows = (
        [
            condition,
            label,
            ep.seed,
            _random_count(cfg, ep),
            ep.coverage_m2,
            ep.coverage_fraction,
            ep.time_to(0.9),
        ]
        for condition, by_label in results.items()
        for label, episodes in by_label.items()
        for ep in episodes
    )
    table = csv_bytes(header, rows)
    names = list(results)
    lines = [
        f"Fraction of the coverable area covered in {cfg.episode.duration:g} s on {seeds} held-out "
        f"maps (mean [95% CI]); sparse: 1–{DENSE - 1} random obstacles, dense: {DENSE} or more.",
        "",
    ]
    for condition in names:
        lines += [
            f"**{condition}**",
            "",
            "| controller | all maps | sparse | dense |",
            "|---|---|---|---|",
        ]
        for label, s in fractions[condition].items():
            lines.append(
                f"| {label} | {_cell(s['all'])} | {_cell(s['sparse'])} | {_cell(s['dense'])} |"
            )
        lines.append("")
    if gap:
        trained_s, test_s = gap
        lines.append(
            f"Generalization gap of the evolved field: {_cell(trained_s)} on {len(train or [])} "
            f"of its training maps, {_cell(test_s)} on the held-out maps."
        )
    md = ("\n".join(lines).rstrip() + "\n").encode()
    plot = write_tables(out, "maps", table, md)
    if plot is None:
        return MapsReport(fractions, gap)  # type: ignore[arg-type]
    png = plot.map_gallery(results["no failures"]["evolved field"][:GALLERY], out / "maps_gallery")
    write_results(exp, flat, out, figure=False, figures=(png,))
    return MapsReport(fractions, gap)  # type: ignore[arg-type]
