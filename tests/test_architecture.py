"""ARCHITECTURE.md names every source file, and the core's modules import down the layers."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAP = (ROOT / "ARCHITECTURE.md").read_text()
CORE = ROOT / "crates" / "physfield-core" / "src"


def test_every_source_file_is_on_the_map() -> None:
    crates = ROOT / "crates"
    missing = []
    for path in sorted(crates.rglob("*.rs")):
        if "target" in path.parts:
            continue
        rel = path.relative_to(path.parents[len(path.relative_to(crates).parts) - 2])
        if f"`{rel.as_posix()}`" not in MAP:
            missing.append(str(path.relative_to(ROOT)))
    for path in sorted((ROOT / "python" / "physfield").iterdir()):
        if path.suffix in (".py", ".pyi", ".typed") and f"`{path.name}`" not in MAP:
            missing.append(str(path.relative_to(ROOT)))
    for path in sorted((ROOT / "scripts").glob("*.py")):
        if f"`scripts/{path.name}`" not in MAP:
            missing.append(str(path.relative_to(ROOT)))
    assert missing == [], f"add these to ARCHITECTURE.md: {missing}"


def _layers() -> dict[str, int]:
    layers = {}
    for layer, module in re.findall(r"^\| (\d+) \| `src/([a-z_/]+)\.rs` \|", MAP, re.M):
        name = module.removesuffix("/mod").split("/")[0]
        layers.setdefault(name, int(layer))
    return layers


def test_core_modules_import_only_from_lower_layers() -> None:
    layers = _layers()
    assert layers["config"] < layers["field"] < layers["scenario"] < layers["controllers"]
    assert layers["controllers"] < layers["episode"] < layers["batch"]
    wrong = []
    for path in sorted(CORE.rglob("*.rs")):
        rel = path.relative_to(CORE).as_posix()
        module = rel.split("/")[0].removesuffix(".rs")
        if module == "lib":
            continue
        text = path.read_text().split("#[cfg(test)]")[0]  # tests may reach across
        for used in re.findall(r"\bcrate::([a-z_]+)", text):
            if used == "error" or used == module:
                continue
            if layers[used] >= layers[module]:
                wrong.append(f"{rel} uses {used}")
    assert wrong == [], wrong


def test_the_core_package_imports_no_extra() -> None:
    """`import physfield` and the everyday commands load none of the optional extras."""
    import subprocess
    import sys

    code = (
        "import sys, physfield, physfield.evolve, physfield.compare, physfield.cli\n"
        "extras = ['torch', 'matplotlib', 'distributed', 'dask', 'gymnasium', 'pettingzoo',"
        " 'stable_baselines3']\n"
        "print(','.join(m for m in extras if m in sys.modules))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == ""
