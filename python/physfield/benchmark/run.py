"""``physfield benchmark``: every world of the suite run by the experiment runner, each into
``OUT/worlds/NAME/``, then one leaderboard (``leaderboard.csv``, ``leaderboard.md``,
``report.html``), written again after every world.

A world's own files are written when it finishes, its ``world.json`` last (atomically):
what it ran (the file, the controllers with their genomes, the seeds). ``resume`` skips a
world whose ``world.json`` matches what it would run, reading its episodes back, so an
interrupted benchmark continues where it stopped and a finished one is not run again.
"""

from __future__ import annotations

import csv
import hashlib
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import physfield
from physfield.backend import Backend
from physfield.benchmark.leaderboard import Leaderboard, cells_of
from physfield.benchmark.page import write_page
from physfield.benchmark.provenance import Provenance
from physfield.benchmark.suite import World, load_world
from physfield.episode import atomic_write
from physfield.errors import RunError
from physfield.experiments.runner import Experiment, run_experiment
from physfield.genomes import GenomeSource

__all__ = ["BenchmarkProgress", "run_benchmark", "world_fingerprint"]

#: Told after every episode: the world's place, the world, the episodes done and its total.
BenchmarkProgress = Callable[[int, World, int, int], None]
WORLD_FILE = "world.json"


def world_fingerprint(exp: Experiment) -> str:
    """What a world runs: its file's text, its controllers (kind, overrides, genome bits),
    its seeds, and the PhysField that runs them."""
    h = hashlib.sha256(f"{physfield.__version__}\n{exp.text}".encode())
    for spec in exp.controllers:
        h.update(json.dumps([spec.label, spec.kind, list(map(list, spec.overrides))]).encode())
        if spec.genome is not None:
            h.update(np.ascontiguousarray(spec.genome, dtype=np.float64).tobytes())
    h.update(json.dumps(exp.seeds).encode())
    return h.hexdigest()


def _values(folder: Path, exp: Experiment, world: World) -> dict[str, dict[str, np.ndarray]]:
    """Each controller's per-episode values of the world's measures, from episodes.csv."""
    measures = [world.measure, *world.beside]
    rows: dict[str, dict[str, list[float]]] = {}
    with (folder / "episodes.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            mine = rows.setdefault(row["controller"], {m: [] for m in measures})
            for m in measures:
                mine[m].append(float(row[m]))
    labels = [spec.label for spec in exp.controllers]
    return {k: {m: np.array(v) for m, v in rows[k].items()} for k in labels if k in rows}


def _prepare(out: Path, resume: bool) -> None:
    """Refuses an ``out`` that holds files a run would overwrite (unless resuming)."""
    if out.exists() and not out.is_dir():
        raise RunError("out", out, "is a file, not a directory")
    if not resume and out.exists() and any(out.iterdir()):
        raise RunError(
            "out", out, "is not empty: continue it with --resume, or choose another --out"
        )


def run_benchmark(
    worlds: list[World],
    out: Path,
    provenance: Provenance,
    seeds: int | None = None,
    quick: bool = False,
    genomes: list[tuple[str, GenomeSource]] | None = None,
    backend: Backend | None = None,
    resume: bool = False,
    progress: BenchmarkProgress | None = None,
    on_world: Callable[[World, bool, float], None] | None = None,
) -> Leaderboard:
    """Runs ``worlds`` into ``out`` and returns their leaderboard (see the module).
    ``on_world`` is told each world, whether it was resumed, and the seconds it took."""
    experiments = [load_world(w, seeds, quick, genomes or []) for w in worlds]
    _prepare(out, resume)
    board = Leaderboard(worlds, {})
    for k, (world, exp) in enumerate(zip(worlds, experiments, strict=True)):
        folder = out / "worlds" / world.name
        fingerprint = world_fingerprint(exp)
        record = folder / WORLD_FILE
        started = time.perf_counter()
        kept = resume and record.exists() and _recorded(record) == fingerprint
        if not kept:
            record.unlink(missing_ok=True)
            per_world = len(exp.controllers) * len(exp.seeds)

            def episodes(
                _k: int, _name: str, done: int, _total: int, k: int = k, total: int = per_world
            ) -> None:
                if progress is not None:
                    progress(k, worlds[k], done, total)

            run_experiment(exp, folder, backend, episodes)
            text = json.dumps({"fingerprint": fingerprint, "seeds": exp.seeds}, indent=1).encode()
            atomic_write(record, lambda f, text=text: f.write(text))
        board.cells[world.name] = cells_of(world, _values(folder, exp, world))
        write_leaderboard(board, out, provenance, experiments[: k + 1])
        if on_world is not None:
            on_world(world, kept, time.perf_counter() - started)
    return board


def _recorded(record: Path) -> str | None:
    try:
        return str(json.loads(record.read_text())["fingerprint"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_leaderboard(
    board: Leaderboard, out: Path, provenance: Provenance, experiments: list[Experiment]
) -> list[Path]:
    """leaderboard.csv, leaderboard.md and report.html of the worlds done so far."""
    seeds = sorted({len(e.seeds) for e in experiments})
    preamble = [
        f"{', '.join(map(str, seeds))} held-out seeds per world and controller (the benchmark "
        "stream); mean [95% CI] (rank). Controllers whose intervals overlap the best share "
        "first place (bold).",
        "",
        f"Command: `{provenance.command}`; commit {provenance.commit}; {provenance.machine}.",
        "",
    ]
    md = board.markdown(preamble).encode()
    csv_text = board.csv()
    atomic_write(out / "leaderboard.csv", lambda f: f.write(csv_text))
    atomic_write(out / "leaderboard.md", lambda f: f.write(md))
    page = write_page(board, out, provenance, experiments)
    return [out / "leaderboard.csv", out / "leaderboard.md", page]
