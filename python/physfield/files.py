"""Reading PhysField's files safely: every failure is one ``FileFormatError`` line that
names the file and what is wrong. Nothing here unpickles: ``.npz`` archives are opened
with ``allow_pickle=False`` and every member is read (and so checked) at once."""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from physfield.errors import PhysFieldError

__all__ = [
    "FileFormatError",
    "read_genome",
    "read_npy_or_npz",
    "read_npz",
    "read_policy_json",
    "read_text",
]

POLICY_FORMAT = "physfield-policy/1"


class FileFormatError(PhysFieldError):
    """A file is missing, unreadable, or not what it should be."""


def _problem(err: BaseException) -> str:
    if isinstance(err, FileNotFoundError):
        return "does not exist"
    if isinstance(err, IsADirectoryError):
        return "is a directory, not a file"
    if isinstance(err, OSError) and err.strerror:
        return f"cannot read ({err.strerror})"
    if isinstance(err, ValueError) and "pickle" in str(err):
        return "holds pickled data, which PhysField never loads"
    return "is truncated or not a NumPy file"


def read_npy_or_npz(path: Path, what: str) -> np.ndarray | dict[str, np.ndarray]:
    """An ``.npy`` array, or every member of an ``.npz`` archive (read eagerly)."""
    try:
        data = np.load(path, allow_pickle=False)
        if isinstance(data, np.lib.npyio.NpzFile):
            with data:
                return {name: data[name] for name in data.files}
        return np.asarray(data)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, KeyError) as err:
        raise FileFormatError(f"{what} {path}: {_problem(err)}") from None


def read_npz(
    path: Path, what: str, required: Sequence[str], dtypes: dict[str, str] | None = None
) -> dict[str, np.ndarray]:
    """Every member of an ``.npz`` archive; ``required`` members must be there, and each
    member named in ``dtypes`` must be of that kind ('f' float, 'i' integer, 'U' text, 'b'
    bool; integers also pass as floats)."""
    data = read_npy_or_npz(path, what)
    if not isinstance(data, dict):
        raise FileFormatError(f"{what} {path}: is a single .npy array, not an .npz archive")
    missing = [name for name in required if name not in data]
    if missing:
        raise FileFormatError(f"{what} {path}: has no {missing[0]!r} array")
    for name, kind in (dtypes or {}).items():
        if name not in data:
            continue
        actual = data[name].dtype.kind
        ok = actual == kind or (kind == "f" and actual in "iu") or (kind == "i" and actual == "u")
        if not ok:
            raise FileFormatError(
                f"{what} {path}: array {name!r} has dtype {data[name].dtype}, expected "
                f"{ {'f': 'float', 'i': 'integer', 'U': 'text', 'b': 'bool'}[kind] }"
            )
    return data


def read_text(path: Path, what: str) -> str:
    """A UTF-8 text file."""
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as err:
        raise FileFormatError(f"{what} {path}: {_problem(err)}") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{what} {path}: is not a text file") from None


def read_policy_json(path: Path) -> np.ndarray:
    """The genome of a policy exported by ``physfield export`` (its ``.json``)."""
    what = "policy file"
    try:
        policy = json.loads(read_text(path, what))
    except json.JSONDecodeError as err:
        raise FileFormatError(
            f"{what} {path}: is not JSON ({err.msg} at line {err.lineno})"
        ) from None
    if not isinstance(policy, dict) or policy.get("format") != POLICY_FORMAT:
        found = policy.get("format") if isinstance(policy, dict) else type(policy).__name__
        raise FileFormatError(f"{what} {path}: format is {found!r}, expected {POLICY_FORMAT!r}")
    genome = policy.get("genome")
    if not isinstance(genome, list) or not all(
        isinstance(g, int | float) and not isinstance(g, bool) and math.isfinite(g) for g in genome
    ):
        raise FileFormatError(f"{what} {path}: 'genome' must be a list of finite numbers")
    return np.array(genome, dtype=np.float64)


def read_genome(path: Path) -> np.ndarray:
    """A genome from a ``.npy`` array, an ``.npz`` holding a ``genome`` array (a run's
    ``best.npz``), a run directory (its ``best.npz``) or an exported ``policy.json``."""
    if path.is_dir():
        path = path / "best.npz"
    if path.suffix == ".json":
        return read_policy_json(path)
    data = read_npy_or_npz(path, "genome file")
    if isinstance(data, dict):
        if "genome" not in data:
            raise FileFormatError(f"genome file {path}: has no 'genome' array")
        data = data["genome"]
    if data.dtype.kind not in "fiu" or data.ndim != 1:
        raise FileFormatError(
            f"genome file {path}: must hold a 1-D array of numbers, got {data.dtype} "
            f"of shape {data.shape}"
        )
    genome = np.asarray(data, dtype=np.float64)
    if not np.isfinite(genome).all():
        raise FileFormatError(f"genome file {path}: holds NaN or infinite genes")
    return genome
