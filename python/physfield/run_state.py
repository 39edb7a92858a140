"""A run directory's state on disk: the checks before a run starts or resumes, the
pickle-free checkpoint (``CHECKPOINT_FORMAT``: one ``state_json`` text member for the
scalars, float arrays for the rest), and ``history.csv``, ``history.npz`` and ``best.npz``
written from the state, each atomically and the checkpoint last."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from physfield.config import Config
from physfield.episode import atomic_write
from physfield.errors import RunError
from physfield.files import FileFormatError, read_npz
from physfield.optimizers import Optimizer
from physfield.rundir import RunDir
from physfield.simulation import genome_size

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "GenerationRecord",
    "checkpoint_parts",
    "first_difference",
    "history_csv",
    "prepare_run",
    "restore_state",
    "write_run_files",
]

CONFIG, HISTORY, HISTORY_GENOMES, BEST, CHECKPOINT = (
    RunDir.CONFIG,
    RunDir.HISTORY,
    RunDir.HISTORY_GENOMES,
    RunDir.BEST,
    RunDir.CHECKPOINT,
)
CHECKPOINT_FORMAT, CHECKPOINT_VERSION = "physfield-checkpoint", 1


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


def first_difference(a: Config, b: Config) -> str:
    da, db = a.model_dump(mode="json"), b.model_dump(mode="json")
    for section in da:
        for key in da[section]:
            if da[section][key] != db[section][key]:
                return (
                    f"{section}.{key} ({db[section][key]!r} in the run, {da[section][key]!r} now)"
                )
    return "nothing"


def prepare_run(cfg: Config, out: Path, resume: bool) -> bool:
    """Checks ``out`` may be used; True when it already holds this run, complete."""
    run = RunDir(out)
    role = "resume" if resume else "out"
    if out.exists() and not out.is_dir():
        raise RunError(role, out, "is a file, not a directory")
    if not run.has_config:
        if resume:
            raise RunError(role, out, f"holds no run to resume (no {CONFIG})")
        # The lock and a temporary file of an interrupted write are not a user's files.
        if out.exists() and any(
            f.name != RunDir.LOCK and not f.name.endswith(".tmp") for f in out.iterdir()
        ):
            raise RunError(role, out, "holds files that are not a PhysField run")
        return False
    if resume and (run / RunDir.LEGACY_CHECKPOINT).exists() and not (run / CHECKPOINT).exists():
        raise RunError(
            role,
            out,
            f"its {RunDir.LEGACY_CHECKPOINT} is a pickle from an older PhysField, which is "
            "never read (a pickle can run code); start the run again",
        )
    stored = run.config()
    if stored != cfg:
        if resume:
            raise RunError(
                role, out, f"config differs from the run's: {first_difference(cfg, stored)}"
            )
        raise RunError(role, out, "holds a different run; choose another directory")
    if not resume and not run.complete:
        raise RunError(role, out, "holds an unfinished run", resumable=True)
    return run.complete


def history_csv(rows: list[GenerationRecord]) -> bytes:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(GenerationRecord.__dataclass_fields__)
    for row in rows:
        # vars, not asdict: a flat record needs no deep copy (one per row per generation).
        writer.writerow(repr(v) if isinstance(v, float) else v for v in vars(row).values())
    return text.getvalue().encode()


def write_run_files(out: Path, cfg: Config, state: dict[str, Any]) -> None:
    """history.csv, history.npz and best.npz from the state, then the state itself."""
    history = history_csv(state["history"])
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
            config_hash=np.array(state["config_hash"]),
        ),
    )
    scalars, arrays = checkpoint_parts(state, genomes)
    atomic_write(out / CHECKPOINT, lambda f: np.savez(f, **arrays, state_json=np.array(scalars)))


def checkpoint_parts(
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
        "history": [dict(vars(r)) for r in state["history"]],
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


def restore_state(path: Path, cfg: Config, optimizer: Optimizer) -> dict[str, Any]:
    """The state saved by ``checkpoint_parts``, checked, ``optimizer`` (a fresh one for
    ``cfg``) loaded with its own; any fault is one line naming the file."""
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
