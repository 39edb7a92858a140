"""What produced a leaderboard: the command, the code's commit and the machine, as the
benchmark's files and page name them."""

from __future__ import annotations

import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Provenance"]


@dataclass(frozen=True)
class Provenance:
    """What produced a leaderboard: the command, the code's commit and the machine."""

    command: str
    commit: str
    machine: str

    @classmethod
    def here(cls, command: str) -> Provenance:
        return cls(command, _commit(), _machine())


def _commit() -> str:
    """The git commit of the source tree the package runs from, or its version."""
    from importlib.metadata import version

    root = Path(__file__).resolve().parents[3]
    if not (root / "crates" / "physfield-core").is_dir():  # an installed wheel
        return f"physfield {version('physfield')}"
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        return head + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return f"physfield {version('physfield')}"


def _machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {model}, {platform.system()}"
