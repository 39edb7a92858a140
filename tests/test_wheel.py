"""The wheel installs and runs without Rust: `make wheel`'s abi3 wheel goes into a fresh
virtual environment whose PATH has no cargo or rustc, which then runs the main job and the
README's Python tour."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _wheel(tmp: Path) -> Path:
    """`make wheel`'s wheel, or one built here when dist/ holds none (a plain pytest run)."""
    built = sorted((ROOT / "dist").glob("physfield-*-cp311-abi3-*.whl"))
    if built:
        return built[-1]
    maturin = shutil.which("maturin")
    if maturin is None:
        pytest.fail("no wheel in dist/ and no maturin to build one: run `make wheel`")
    out = tmp / "dist"
    subprocess.run(
        [maturin, "build", "--release", "--quiet", "--out", str(out)], cwd=ROOT, check=True
    )
    return next(out.glob("*.whl"))


def _tour() -> str:
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"^## Python\n.*?```python\n(.*?)```", readme, re.S | re.M)
    assert len(blocks) == 1, "the README's Python tour is one ```python block under ## Python"
    return blocks[0]


def test_the_wheel_installs_and_runs_without_rust(tmp_path: Path) -> None:
    wheel = _wheel(tmp_path)
    assert re.search(r"-cp311-abi3-manylinux_\d+_\d+_x86_64\.whl$", wheel.name), wheel.name
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    bin_dir = venv / "bin"
    # Only the venv and the system's own directories: no ~/.cargo/bin, no rustup.
    path = os.pathsep.join([str(bin_dir), "/usr/bin", "/bin"])
    for tool in ("cargo", "rustc", "maturin"):
        assert shutil.which(tool, path=path) is None, f"{tool} is on the test's PATH"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CARGO", "RUSTUP", "VIRTUAL"))}
    env.update(PATH=path, PYTHONPATH="", PIP_DISABLE_PIP_VERSION_CHECK="1")

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        result = subprocess.run(
            args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert result.returncode == 0, result.stdout + result.stderr
        return result

    run(str(bin_dir / "python"), "-m", "pip", "install", "--quiet", str(wheel))
    where = run(str(bin_dir / "python"), "-c", "import physfield; print(physfield.__file__)")
    assert Path(where.stdout.strip()).is_relative_to(venv), where.stdout
    evolve = run(str(bin_dir / "physfield"), "evolve", "--preset", "paper-30s", "--out", "run")
    assert "best genome 54.2 m²" in evolve.stdout, evolve.stdout
    assert (tmp_path / "run" / "summary.json").exists()
    # The shipped experiment files travel in the wheel (comms and rooms read theirs).
    shipped = "from physfield.experiments import comms, rooms; print(len(comms.GRID))"
    assert run(str(bin_dir / "python"), "-c", shipped).stdout.strip() == "16"
    (tmp_path / "tour.py").write_text(_tour())
    run(str(bin_dir / "python"), "tour.py")
    assert (tmp_path / "runs" / "ep" / "episode.npz").exists()
