"""``physfield bench --scale``: cost and accuracy of the field at swarm scale.

Squares of side 20 to 320 m at the paper's density (one agent per 80 m²), each timed as a
30 s coverage-aware episode on one thread with a random genome: the ``direct`` sum, the
``split`` solver (docs/model.md#the-split-solver) and the correlated walk, the floor of
an episode with no field at all. The split solver's force error against the direct sum,
and the peak memory of a split episode, come with each size.
"""

from __future__ import annotations

import itertools
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import physfield as pf
from physfield.episode import atomic_write

SIDES: tuple[float, ...] = (20.0, 40.0, 80.0, 160.0, 320.0)
#: The paper's density: 5 agents on 20 m × 20 m.
M2_PER_AGENT = 80.0
METHODS: tuple[str, ...] = ("direct", "split", "walk")


def scale_config(side: float, method: str, duration: float = 30.0) -> pf.Config:
    """The ``swarm-30s`` world on a square of ``side`` at the paper's density; ``method``
    is a field solver, or ``walk`` for the correlated walk."""
    solver = "direct" if method == "walk" else method
    kind = "correlated-walk" if method == "walk" else "physfield"
    return pf.Config.preset("swarm-30s").with_overrides(
        {
            "area.width": side,
            "area.height": side,
            "agents.count": max(1, round(side * side / M2_PER_AGENT)),
            "field.solver": solver,
            "controller.kind": kind,
            "episode.duration": duration,
        }
    )


def force_error(side: float, points: int = 1000, radius: float | None = None) -> float:
    """max |F_split − F_direct| / rms |F_direct| over random points of the area, on
    uniform ±100 weights."""
    split = scale_config(side, "split")
    if radius is not None:
        split = split.with_overrides({"field.split_radius": radius})
    direct = split.with_overrides({"field.solver": "direct"})
    rng = np.random.default_rng(7)
    weights = rng.uniform(-100, 100, split.core().generators)
    agents = rng.uniform(0, [split.area.width, split.area.height], (points, 2))
    want = pf.config_force(direct, agents, weights)
    got = pf.config_force(split, agents, weights)
    rms = float(np.sqrt(np.mean(np.sum(want**2, axis=1))))
    return float(np.max(np.linalg.norm(got - want, axis=1)) / rms)


_MEMORY_PROBE = """
import resource, sys, numpy as np, physfield as pf
from physfield.scale import scale_config

def peak_kb():
    # VmHWM starts afresh with the new program; ru_maxrss carries the parent's peak over
    # an exec on Linux, so it is only the fallback.
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmHWM"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

cfg = scale_config(float(sys.argv[1]), sys.argv[2])
genome = None if sys.argv[2] == "walk" else np.zeros((1, cfg.core().genome_size))
before = peak_kb()
pf.evaluate(cfg, genome, [1], threads=1)
print(peak_kb() - before)
"""


def peak_memory_mb(side: float, method: str) -> float:
    """How much one episode raises a fresh process's peak resident memory (beyond what
    importing and compiling the config took), MB."""
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    args = [sys.executable, "-c", _MEMORY_PROBE, str(side), method]
    out = subprocess.run(args, capture_output=True, text=True, check=True, env=env)
    return int(out.stdout.split()[-1]) / 1024


def episode_seconds(sides: Sequence[float], repeats: int) -> dict[tuple[float, str], float]:
    """Median seconds of one 30 s episode on one thread per (side, method), the methods
    interleaved so that the machine's noise falls on all alike."""
    rng = np.random.default_rng(0)
    configs = {(side, m): scale_config(side, m) for side in sides for m in METHODS}
    genomes = {
        key: rng.standard_normal((1, cfg.core().genome_size)) for key, cfg in configs.items()
    }
    times: dict[tuple[float, str], list[float]] = {key: [] for key in configs}
    for r in range(repeats + 1):
        for key, cfg in configs.items():
            genome = None if key[1] == "walk" else genomes[key]
            start = time.perf_counter()
            pf.evaluate(cfg, genome, [r], threads=1)
            if r > 0:  # the first round warms up
                times[key].append(time.perf_counter() - start)
    return {key: statistics.median(t) for key, t in times.items()}


def scale_table(
    sides: Sequence[float] = SIDES, repeats: int = 3, out: Path | None = None
) -> list[dict[str, Any]]:
    """The scale figures per side; with ``out``, also ``scale.json`` and ``scale.png``
    there."""
    seconds = episode_seconds(sides, repeats)
    rows = []
    for side in sides:
        agents = scale_config(side, "split").agents.count
        ms = {m: 1e3 * seconds[(side, m)] for m in METHODS}
        rows.append(
            {
                "side_m": side,
                "agents": agents,
                "ms_per_episode": ms,
                "real_time_factor": {m: 30.0 / (ms[m] / 1e3) for m in METHODS},
                "split_over_walk": ms["split"] / ms["walk"],
                "force_error": force_error(side),
                "memory_mb": {m: peak_memory_mb(side, m) for m in ("direct", "split")},
            }
        )
    for previous, row in itertools.pairwise(rows):
        row["doubling_cost"] = {
            m: row["ms_per_episode"][m] / previous["ms_per_episode"][m] for m in METHODS
        }
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        text = (json.dumps(rows, indent=2) + "\n").encode()
        atomic_write(out / "scale.json", lambda f: f.write(text))
        _figure(rows, out / "scale.png")
    return rows


def _figure(rows: list[dict[str, Any]], path: Path) -> None:
    """ms per episode against the side, log–log, one line per method."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(5.5, 4))
    sides = [r["side_m"] for r in rows]
    labels = {"direct": "direct sum", "split": "split solver", "walk": "correlated walk (no field)"}
    for m in METHODS:
        ax.loglog(sides, [r["ms_per_episode"][m] for r in rows], "o-", label=labels[m])
    ax.set_xlabel("side of the square, m (one agent per 80 m²)")
    ax.set_ylabel("ms per 30 s episode, one core")
    ax.set_xticks(sides, [f"{s:g}" for s in sides])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)


def print_table(rows: list[dict[str, Any]]) -> None:
    print(
        "side  agents  direct ms  split ms  walk ms  split/walk  split x real time  "
        "doubling (direct/split/walk)  force error  memory MB (direct/split)"
    )
    for r in rows:
        ms, d = r["ms_per_episode"], r.get("doubling_cost")
        doubling = "—" if d is None else f"{d['direct']:.1f} / {d['split']:.1f} / {d['walk']:.1f}"
        memory = r["memory_mb"]
        print(
            f"{r['side_m']:>4g}  {r['agents']:>6}  {ms['direct']:>9.1f}  {ms['split']:>8.1f}  "
            f"{ms['walk']:>7.1f}  {r['split_over_walk']:>10.2f}  "
            f"{r['real_time_factor']['split']:>17.0f}  {doubling:>28}  "
            f"{r['force_error']:>11.1e}  {memory['direct']:.1f} / {memory['split']:.1f}"
        )
