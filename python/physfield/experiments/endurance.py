"""``physfield experiment endurance``: every controller on a 90-minute search with batteries
(the sar preset: fixed wings, then multirotors), on held-out seeds. The experiment is a file
in the package (``files/endurance.toml``) run by the runner, which writes its tables; this
module adds the figures that show the sorties: the covered area over time, and how many
agents are in the air (each swap a dip)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from physfield.backend import Backend
from physfield.compare import ControllerSpec
from physfield.config import Config
from physfield.episode import Episode, coverage_curves
from physfield.experiments.runner import ExperimentProgress, run_experiment, shipped, write_results

__all__ = ["airborne_curves", "run_endurance"]


def airborne_curves(episodes: list[Episode]) -> tuple[np.ndarray, np.ndarray]:
    """The sample times and, per episode, the agents in the air at each (episodes × samples):
    an agent on the ground at a base, or out for good, has no position."""
    flying = [np.sum(~np.isnan(ep.trajectory[:, :, 0]), axis=1) for ep in episodes]
    return episodes[0].times, np.array(flying, dtype=np.float64)


def run_endurance(
    cfg: Config,
    field: ControllerSpec,
    seeds: int,
    out: Path,
    backend: Backend | None = None,
    progress: ExperimentProgress | None = None,
) -> dict[str, dict[str, list[Episode]]]:
    """``field``, then every controller of the experiment file, on ``seeds`` held-out seeds
    of ``cfg`` (which must have batteries). Writes the runner's files, and per condition
    ``endurance_coverage_<condition>.png`` and ``endurance_airborne_<condition>.png``."""
    if not cfg.energy.capacity > 0:
        raise ValueError("the endurance experiment needs batteries (energy.capacity > 0)")
    exp = shipped("endurance", cfg, [field], seeds)
    results = run_experiment(exp, out, backend, progress, figure=False)
    try:
        from physfield import plot
    except ImportError:
        return results
    figures = []
    for condition, by_label in results.items():
        title = f"{condition}, {seeds} held-out seeds, mean and 95% CI"
        name = condition.replace(" ", "_")
        covered = {label: coverage_curves(eps) for label, eps in by_label.items()}
        figures.append(plot.coverage_over_time(covered, out / f"endurance_coverage_{name}", title))
        flying = {label: airborne_curves(eps) for label, eps in by_label.items()}
        figures.append(
            plot.coverage_over_time(
                flying, out / f"endurance_airborne_{name}", title, ylabel="agents in the air"
            )
        )
    write_results(exp, results, out, figure=False, figures=tuple(figures))
    return results
