"""The evolution loop (SPEC section 3) and its run directory.

A run directory holds:

- ``config.toml``: the full resolved config, ``[evolution]`` included;
- ``history.csv``: one row per generation: evaluations so far, fitness min / mean / max /
  std, best so far, wall seconds since the run began;
- ``history.npz``: every generation's best genome (``genomes``, generations × genes), its
  ``fitness`` and ``generation`` (no pickled objects);
- ``best.npz``: the best genome so far, its fitness, generation and the config hash;
- ``checkpoint.npz``: optimizer and random state after the last whole generation, in a
  versioned format without pickles (``CHECKPOINT_FORMAT``: one ``state_json`` text member
  for the scalars, float arrays for the rest);
- ``summary.json`` (at the end): the best genome against random genomes and the static
  field on fresh test seeds.

Every file is written atomically, the checkpoint last, and ``history.csv`` and
``best.npz`` are rebuilt from the checkpoint on resume, so a run killed at any moment
(even ``kill -9``) resumes to exactly the files of an uninterrupted run, wall-clock columns
aside.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from physfield.backend import Backend, LocalBackend
from physfield.config import Config
from physfield.episode import atomic_write
from physfield.errors import ClusterError, PhysFieldError
from physfield.files import FileFormatError, read_npz
from physfield.optimizers import CMAES, GeneticAlgorithm, Optimizer
from physfield.simulation import genome_size
from physfield.stats import describe

__all__ = [
    "GenerationRecord",
    "Interrupted",
    "RunError",
    "evolve",
    "generation_best",
    "generation_seeds",
    "make_optimizer",
    "test_seeds",
]

CONFIG, HISTORY, HISTORY_GENOMES, BEST, CHECKPOINT, SUMMARY = (
    "config.toml",
    "history.csv",
    "history.npz",
    "best.npz",
    "checkpoint.npz",
    "summary.json",
)
# A checkpoint of the pickle era: never read, since a crafted pickle runs any code.
LEGACY_CHECKPOINT = "checkpoint.pkl"
CHECKPOINT_FORMAT, CHECKPOINT_VERSION = "physfield-checkpoint", 1
# Held (flock) by the one evolve process writing the run; its pid is written inside.
LOCK = ".lock"


class RunError(PhysFieldError):
    """A run directory cannot be used as asked (it holds another run, or none to resume)."""


class Interrupted(RunError):
    """The run was asked to stop; its files are those of the last whole generation."""


def _held_by_another(out: Path, lock: Path) -> RunError:
    """The refusal while another process holds the run's lock, naming its pid."""
    try:
        pid = lock.read_text().strip()
    except OSError:
        pid = ""
    holder = f"pid {pid}" if pid.isdigit() else "another process"
    return RunError(f"--out {out}: another evolve ({holder}) is writing this run")


@contextmanager
def _run_lock(out: Path) -> Iterator[None]:
    """An exclusive ``flock`` on ``out/.lock`` for as long as the run writes; the OS drops
    it when the holder dies, so a killed run never leaves the directory locked."""
    lock = out / LOCK
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _held_by_another(out, lock) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)


def _refuse_if_locked(out: Path) -> None:
    """Refuses, writing nothing, while another process holds the run's lock."""
    lock = out / LOCK
    if not lock.exists():
        return
    fd = os.open(lock, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _held_by_another(out, lock) from None
    finally:
        os.close(fd)


@dataclass(frozen=True)
class GenerationRecord:
    """One row of ``history.csv``."""

    generation: int
    evaluations: int
    min: float
    mean: float
    max: float
    std: float
    best_so_far: float
    wall_seconds: float


def generation_seeds(run_seed: int, generation: int, count: int) -> np.ndarray:
    """The episode seeds every individual of one generation is evaluated on."""
    return np.random.SeedSequence([run_seed, 1, generation]).generate_state(count, np.uint64)


def test_seeds(run_seed: int, count: int) -> np.ndarray:
    """Fresh seeds for the final comparison, disjoint in stream from every training seed."""
    return np.random.SeedSequence([run_seed, 2]).generate_state(count, np.uint64)


def make_optimizer(cfg: Config) -> Optimizer:
    """The optimizer the ``[evolution]`` section asks for."""
    e = cfg.evolution
    d = genome_size(cfg)
    if e.optimizer == "cma":
        return CMAES(d, e.population, e.cma_sigma, e.seed)
    return GeneticAlgorithm(
        d, e.population, e.selectivity, e.mutation_rate, e.mutation_sigma, e.seed
    )


def generation_best(run: str | Path, generation: int) -> tuple[np.ndarray, float]:
    """The best genome of one generation of a run, and its fitness (from history.npz)."""
    path = Path(run) / HISTORY_GENOMES
    h = read_npz(path, "history", ["genomes", "fitness"], {"genomes": "f", "fitness": "f"})
    genomes, fitness = h["genomes"], h["fitness"]
    if genomes.ndim != 2 or len(fitness) != len(genomes):
        raise FileFormatError(f"history {path}: genomes and fitness disagree in shape")
    if not 0 <= generation < len(genomes):
        raise RunError(
            f"--generation {generation}: {path} holds generations 0 to {len(genomes) - 1}"
        )
    return np.asarray(genomes[generation], dtype=np.float64), float(fitness[generation])


def _first_difference(a: Config, b: Config) -> str:
    da, db = a.model_dump(mode="json"), b.model_dump(mode="json")
    for section in da:
        for key in da[section]:
            if da[section][key] != db[section][key]:
                return (
                    f"{section}.{key} ({db[section][key]!r} in the run, {da[section][key]!r} now)"
                )
    return "nothing"


def _prepare(cfg: Config, out: Path, resume: bool) -> bool:
    """Checks ``out`` may be used; True when it already holds this run, complete."""
    if out.exists() and not out.is_dir():
        raise RunError(f"--out {out}: is a file, not a directory")
    stored_path = out / CONFIG
    if not stored_path.exists():
        if resume:
            raise RunError(f"--resume {out}: holds no run to resume (no {CONFIG})")
        # The lock and a temporary file of an interrupted write are not a user's files.
        ours = {LOCK}
        if out.exists() and any(
            f.name not in ours and not f.name.endswith(".tmp") for f in out.iterdir()
        ):
            raise RunError(f"--out {out}: holds files that are not a PhysField run")
        return False
    if resume and (out / LEGACY_CHECKPOINT).exists() and not (out / CHECKPOINT).exists():
        raise RunError(
            f"--resume {out}: its {LEGACY_CHECKPOINT} is a pickle from an older PhysField, "
            "which is never read (a pickle can run code); start the run again"
        )
    stored = Config.from_toml(stored_path)
    if stored != cfg:
        if resume:
            raise RunError(
                f"--resume {out}: config differs from the run's: {_first_difference(cfg, stored)}"
            )
        raise RunError(f"--out {out}: holds a different run; choose another --out")
    complete = (out / SUMMARY).exists()
    if not resume and not complete:
        raise RunError(f"--out {out}: holds an unfinished run; continue it with --resume {out}")
    return complete


def _history_csv(rows: list[GenerationRecord]) -> bytes:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(GenerationRecord.__dataclass_fields__)
    for row in rows:
        writer.writerow(repr(v) if isinstance(v, float) else v for v in asdict(row).values())
    return text.getvalue().encode()


def _write_files(out: Path, cfg: Config, state: dict[str, Any]) -> None:
    """history.csv, history.npz and best.npz from the state, then the state itself."""
    history = _history_csv(state["history"])
    atomic_write(out / HISTORY, lambda f: f.write(history))
    bests = state["generation_bests"]
    genomes = np.array([b["genome"] for b in bests]).reshape(len(bests), genome_size(cfg))
    atomic_write(
        out / HISTORY_GENOMES,
        lambda f: np.savez(
            f,
            genomes=genomes,
            fitness=np.array([b["fitness"] for b in bests], dtype=np.float64),
            generation=np.arange(len(bests), dtype=np.int64),
        ),
    )
    best = state["best"]
    atomic_write(
        out / BEST,
        lambda f: np.savez(
            f,
            genome=best["genome"],
            fitness=best["fitness"],
            generation=best["generation"],
            config_hash=np.array(cfg.fingerprint()),
        ),
    )
    scalars, arrays = _checkpoint(state, genomes)
    atomic_write(out / CHECKPOINT, lambda f: np.savez(f, **arrays, state_json=np.array(scalars)))


def _checkpoint(
    state: dict[str, Any], generation_genomes: np.ndarray
) -> tuple[str, dict[str, np.ndarray]]:
    """The state as JSON text and plain arrays (no object arrays, nothing to unpickle);
    ``generation_genomes`` are the generations' best genomes as history.npz holds them."""
    opt_scalars, opt_arrays = state["optimizer"].save_state()
    bests = state["generation_bests"]
    scalars = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "config_hash": state["config_hash"],
        "generation": state["generation"],
        "wall_seconds": state["wall_seconds"],
        "history": [asdict(r) for r in state["history"]],
        "best_fitness": state["best"]["fitness"],
        "best_generation": state["best"]["generation"],
        "generation_fitness": [b["fitness"] for b in bests],
        "optimizer": opt_scalars,
    }
    arrays = {
        "best_genome": np.asarray(state["best"]["genome"], dtype=np.float64),
        "generation_genomes": generation_genomes,
        **{f"optimizer_{k}": v for k, v in opt_arrays.items()},
    }
    return json.dumps(scalars), arrays


def _restore(path: Path, cfg: Config) -> dict[str, Any]:
    """The state saved by ``_checkpoint``, checked; any fault is one line naming the file."""
    data = read_npz(path, "checkpoint", ["state_json", "best_genome", "generation_genomes"])
    try:
        scalars = json.loads(str(data["state_json"]))
        if scalars.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("is not a PhysField checkpoint")
        if scalars.get("version") != CHECKPOINT_VERSION:
            raise ValueError(
                f"has format version {scalars.get('version')!r}; "
                f"this PhysField reads version {CHECKPOINT_VERSION}"
            )
        if scalars["config_hash"] != cfg.fingerprint():
            raise ValueError("belongs to another config than the run's config.toml")
        d = genome_size(cfg)
        best_genome = np.asarray(data["best_genome"], dtype=np.float64)
        genomes = np.asarray(data["generation_genomes"], dtype=np.float64)
        generation = int(scalars["generation"])
        history = [GenerationRecord(**row) for row in scalars["history"]]
        fitness = [float(f) for f in scalars["generation_fitness"]]
        if best_genome.shape != (d,) or genomes.shape != (generation, d):
            raise ValueError(f"holds genomes of the wrong shape for {d} genes")
        if not (len(history) == len(fitness) == generation):
            raise ValueError("history and generation count disagree")
        optimizer = make_optimizer(cfg)
        prefix = "optimizer_"
        opt_arrays = {k[len(prefix) :]: v for k, v in data.items() if k.startswith(prefix)}
        optimizer.load_state(scalars["optimizer"], opt_arrays)
    except FileFormatError:
        raise
    except (ValueError, KeyError, TypeError) as err:
        text = str(err) if isinstance(err, ValueError) else f"lacks or mistypes {err}"
        if isinstance(err, json.JSONDecodeError):
            text = "has a damaged state_json"
        raise FileFormatError(f"checkpoint {path}: {text}") from None
    return {
        "config_hash": scalars["config_hash"],
        "generation": generation,
        "optimizer": optimizer,
        "history": history,
        "best": {
            "genome": best_genome,
            "fitness": float(scalars["best_fitness"]),
            "generation": int(scalars["best_generation"]),
        },
        "generation_bests": [
            {"genome": g, "fitness": f} for g, f in zip(genomes, fitness, strict=True)
        ],
        "wall_seconds": float(scalars["wall_seconds"]),
    }


def _summary(cfg: Config, best_genome: np.ndarray, backend: Backend) -> dict[str, Any]:
    e = cfg.evolution
    seeds = test_seeds(e.seed, e.test_seeds)
    rng = np.random.default_rng(np.random.SeedSequence([e.seed, 3]))
    randoms = rng.standard_normal((e.test_seeds, genome_size(cfg)))
    best = backend.evaluate(cfg, best_genome[None, :], seeds)[0]
    random_scores = backend.evaluate(cfg, randoms, seeds)
    static = backend.evaluate(cfg, None, seeds)[0]
    # Random genomes: the interval is over the per-genome means, the std over all episodes.
    random_stats = describe(random_scores.mean(axis=1))
    random_stats["std"] = float(random_scores.std(ddof=1))
    best_stats, static_stats = describe(best), describe(static)
    return {
        "test_seeds": [int(s) for s in seeds],
        "episode_seconds": cfg.episode.duration,
        "best": best_stats,
        "random_genomes": random_stats,
        "static_field": static_stats,
        "best_over_random": best_stats["mean"] / random_stats["mean"] - 1.0,
        "best_over_static": best_stats["mean"] / static_stats["mean"] - 1.0,
    }


def evolve(
    cfg: Config,
    out: str | Path,
    resume: bool = False,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    backend: Backend | None = None,
    on_episodes: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Runs (or resumes) an evolution into ``out`` and returns its summary.

    ``should_stop`` is asked after every whole generation; when it says yes the run stops
    with ``Interrupted``, its checkpoint that of the generation just written. A write that
    fails (a full disk, a read-only directory) stops the run with ``RunError``, the last
    checkpoint intact. ``backend`` runs the episodes (this machine's cores by default, or
    a ``physfield.distributed.DaskBackend``); the files are the same on any backend, and a
    run may be resumed on another. A cluster that fails stops the run with
    ``ClusterError``, the last checkpoint intact. ``on_episodes`` is called as episodes
    finish with the number of the run's generation episodes done so far."""
    out = Path(out)
    _refuse_if_locked(out)
    if _prepare(cfg, out, resume):
        return json.loads((out / SUMMARY).read_text())
    out.mkdir(parents=True, exist_ok=True)
    with _run_lock(out):
        try:
            return _evolve_locked(
                cfg, out, resume, on_generation, should_stop, backend or LocalBackend(), on_episodes
            )
        except ClusterError as err:
            raise ClusterError(
                f"{err}; the last checkpoint is intact: continue with physfield evolve "
                f"--resume {out}"
            ) from None
        except OSError as err:
            raise RunError(
                f"--out {out}: cannot write ({err.strerror or err}); the last checkpoint is "
                f"intact: fix that and continue with --resume {out}"
            ) from None


def _evolve_locked(
    cfg: Config,
    out: Path,
    resume: bool,
    on_generation: Callable[[GenerationRecord], None] | None,
    should_stop: Callable[[], bool] | None,
    backend: Backend,
    on_episodes: Callable[[int], None] | None,
) -> dict[str, Any]:
    e = cfg.evolution
    checkpoint = out / CHECKPOINT
    # Read (and check) the checkpoint before writing anything: a bad one changes nothing.
    restored = _restore(checkpoint, cfg) if resume and checkpoint.exists() else None
    toml = cfg.to_toml().encode()
    atomic_write(out / CONFIG, lambda f: f.write(toml))
    if restored is not None:
        state = restored
        _write_files(out, cfg, state)  # heal files a kill left a generation ahead
    else:
        state = {
            "config_hash": cfg.fingerprint(),
            "generation": 0,
            "optimizer": make_optimizer(cfg),
            "history": [],
            "best": {"genome": np.zeros(genome_size(cfg)), "fitness": -np.inf, "generation": -1},
            "generation_bests": [],
            "wall_seconds": 0.0,
        }
    started = time.perf_counter() - state["wall_seconds"]
    optimizer: Optimizer = state["optimizer"]
    while state["generation"] < e.generations:
        g = state["generation"]
        population = optimizer.ask()
        before = g * e.population * e.episodes_per_eval
        progress = None if on_episodes is None else (lambda n, b=before: on_episodes(b + n))
        seeds = generation_seeds(e.seed, g, e.episodes_per_eval)
        scores = backend.evaluate(cfg, population, seeds, progress=progress)
        fitness = scores.mean(axis=1)
        optimizer.tell(population, fitness)
        top = int(np.argmax(fitness))
        state["generation_bests"].append(
            {"genome": population[top].copy(), "fitness": float(fitness[top])}
        )
        if fitness[top] > state["best"]["fitness"]:
            state["best"] = {
                "genome": population[top].copy(),
                "fitness": float(fitness[top]),
                "generation": g,
            }
        state["wall_seconds"] = time.perf_counter() - started
        record = GenerationRecord(
            generation=g,
            evaluations=(g + 1) * e.population * e.episodes_per_eval,
            min=float(fitness.min()),
            mean=float(fitness.mean()),
            max=float(fitness.max()),
            std=float(fitness.std()),
            best_so_far=state["best"]["fitness"],
            wall_seconds=state["wall_seconds"],
        )
        state["history"].append(record)
        state["generation"] = g + 1
        _write_files(out, cfg, state)
        if on_generation:
            on_generation(record)
        if should_stop and should_stop() and state["generation"] < e.generations:
            raise Interrupted(
                f"interrupted after generation {g}; continue with physfield evolve --resume {out}"
            )

    summary = _summary(cfg, state["best"]["genome"], backend)
    summary["wall_seconds"] = time.perf_counter() - started
    text = json.dumps(summary, indent=2).encode()
    atomic_write(out / SUMMARY, lambda f: f.write(text))
    return summary
