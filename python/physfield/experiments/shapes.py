"""The paper's Section VI experiment: designed weight-versus-distance response shapes,
each fitted into a genome, run on the same seeds, coverage compared.

Needs the torch extra (``fit_genome``).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from pathlib import Path

import numpy as np

from physfield import streams
from physfield.backend import Backend, LocalBackend
from physfield.config import Config
from physfield.episode import atomic_write
from physfield.simulation import policy_forward
from physfield.stats import describe

__all__ = ["SHAPES", "run_shapes"]

# Target new weight as a function of d = mean agent distance / area diagonal, in [0, 0.8].
SHAPES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "decreasing": lambda d: 90.0 - 225.0 * d,
    "decreasing-gentle": lambda d: 40.0 - 100.0 * d,
    "increasing": lambda d: -90.0 + 225.0 * d,
    "flat-repel": lambda d: np.full_like(d, 50.0),
    "flat-zero": lambda d: np.zeros_like(d),
    "flat-attract": lambda d: np.full_like(d, -50.0),
    "decreasing-then-increasing": lambda d: -60.0 + 1400.0 * (d - 0.3) ** 2,
    "increasing-then-decreasing": lambda d: 60.0 - 1400.0 * (d - 0.3) ** 2,
    "step-repel-near": lambda d: 90.0 * np.tanh((0.25 - d) * 30.0),
}


def run_shapes(
    cfg: Config, seeds: int, out: Path, seed: int = 0, backend: Backend | None = None
) -> dict[str, dict[str, object]]:
    """Fits every shape, runs each on the same ``seeds`` fresh seeds, writes
    ``shapes.csv``, ``shapes.md`` and ``shapes.png``/``.svg`` into ``out``."""
    from physfield import plot
    from physfield.torch import fit_genome

    test = streams.seeds(seed, streams.SHAPES, seeds)
    genomes, fits = [], {}
    for name, shape in SHAPES.items():
        genome, rmse = fit_genome(cfg, lambda x, shape=shape: np.clip(shape(x[:, 0]), -100, 100))
        genomes.append(genome)
        fits[name] = rmse
    backend = backend or LocalBackend()
    scores = backend.evaluate(cfg, np.array(genomes), test)
    static = backend.evaluate(cfg, None, test)[0]
    results: dict[str, dict[str, object]] = {}
    for (name, _), genome, row in zip(SHAPES.items(), genomes, scores, strict=True):
        results[name] = {**describe(row), "fit_rmse": fits[name], "genome": genome}
    results["static field"] = {**describe(static), "fit_rmse": float("nan"), "genome": None}

    out.mkdir(parents=True, exist_ok=True)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["shape", "n", "mean_m2", "std_m2", "ci95_low", "ci95_high", "fit_rmse"])
    lines = [
        f"| shape | coverage m² (mean, 95% CI, n = {seeds}) | fit RMSE |",
        "|---|---|---|",
    ]
    for name, r in sorted(results.items(), key=lambda kv: -float(kv[1]["mean"])):  # type: ignore[arg-type]
        lo, hi = r["ci95"]  # type: ignore[misc]
        writer.writerow([name, r["n"], r["mean"], r["std"], lo, hi, r["fit_rmse"]])
        lines.append(f"| {name} | {r['mean']:.1f} [{lo:.1f}, {hi:.1f}] | {r['fit_rmse']:.1f} |")
    csv_bytes, md = text.getvalue().encode(), ("\n".join(lines) + "\n").encode()
    atomic_write(out / "shapes.csv", lambda f: f.write(csv_bytes))
    atomic_write(out / "shapes.md", lambda f: f.write(md))
    _figure(cfg, results, out / "shapes", plot)
    return results


def _figure(cfg: Config, results: dict[str, dict[str, object]], path: Path, plot) -> Path:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt

    shaped = [(n, r) for n, r in results.items() if r["genome"] is not None]
    fig, axes = plt.subplots(len(shaped), 2, figsize=(8, 1.7 * len(shaped)), squeeze=False)
    d = np.linspace(0, 0.8, 81)
    inputs = np.column_stack([d, np.zeros_like(d), d * 0 + 0.5, d * 0 + 0.5])
    best = max(float(r["ci95"][1]) for _, r in results.items())  # type: ignore[index]
    for (name, r), (left, right) in zip(shaped, axes, strict=True):
        left.plot(d, np.clip(SHAPES[name](d), -100, 100), "--", color="0.5", label="target")
        left.plot(d, policy_forward(cfg, r["genome"], inputs), lw=2, label="fitted network")
        left.set_ylim(-105, 105)
        left.set_ylabel(name, fontsize=8)
        lo, hi = r["ci95"]  # type: ignore[misc]
        right.barh([0], [r["mean"]], xerr=[[r["mean"] - lo], [hi - r["mean"]]], color="C2")
        right.set_xlim(0, best * 1.1)
        right.set_yticks([])
        right.text(0.01, 0.5, f"{r['mean']:.1f} m²", transform=right.transAxes, va="center")
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("mean agent distance / area diagonal")
    axes[-1, 1].set_xlabel("coverage (m², mean and 95% CI)")
    fig.tight_layout()
    return plot.save(fig, path)
