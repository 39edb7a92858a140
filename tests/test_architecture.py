"""ARCHITECTURE.md names every source file; the core's modules import down the layers; the
Python package has no import cycle and no module imports another's private names."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAP = (ROOT / "ARCHITECTURE.md").read_text()
CORE = ROOT / "crates" / "physfield-core" / "src"
PACKAGE = ROOT / "python" / "physfield"


def test_every_source_file_is_on_the_map() -> None:
    crates = ROOT / "crates"
    missing = []
    for path in sorted(crates.rglob("*.rs")):
        if "target" in path.parts:
            continue
        rel = path.relative_to(path.parents[len(path.relative_to(crates).parts) - 2])
        if f"`{rel.as_posix()}`" not in MAP:
            missing.append(str(path.relative_to(ROOT)))
    for path in sorted(PACKAGE.rglob("*")):
        rel = path.relative_to(PACKAGE).as_posix()
        if path.suffix in (".py", ".pyi", ".typed") and f"`{rel}`" not in MAP:
            missing.append(str(path.relative_to(ROOT)))
        if path.suffix == ".toml" and "`presets/`" not in MAP:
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


def _module_name(path: Path) -> str:
    parts = ["physfield", *path.relative_to(PACKAGE).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    rel = Path(*name.split(".")[1:])
    # The extension `_core` is known by its stub.
    return (
        any((PACKAGE / rel).with_suffix(s).exists() for s in (".py", ".pyi"))
        or (PACKAGE / rel / "__init__.py").exists()
    )


def _imports() -> dict[str, set[tuple[str, str | None]]]:
    """Per module of the package, the (module, name) pairs it imports from the package,
    lazy imports inside functions included; name is None for a whole-module import."""
    found: dict[str, set[tuple[str, str | None]]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        edges: set[tuple[str, str | None]] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                edges |= {(a.name, None) for a in node.names if a.name.startswith("physfield")}
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("physfield"):
                assert node.module is not None and node.level == 0, f"{path}: relative import"
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    edges.add((sub, None) if _is_module(sub) else (node.module, alias.name))
        found[_module_name(path)] = edges
    return found


def test_the_python_package_has_no_import_cycle() -> None:
    graph = {m: {target for target, _ in edges} for m, edges in _imports().items()}
    for module in graph:
        graph[module].discard(module)
    cycles, done = [], set()

    def visit(module: str, path: list[str]) -> None:
        if module in path:
            cycles.append(" -> ".join([*path[path.index(module) :], module]))
            return
        if module in done or module not in graph:
            return
        for target in sorted(graph[module]):
            visit(target, [*path, module])
        done.add(module)

    for module in sorted(graph):
        visit(module, [])
    assert cycles == [], cycles


def test_no_module_imports_another_modules_private_names() -> None:
    wrong = []
    for module, edges in _imports().items():
        for target, name in edges:
            private = [p for p in target.split(".")[1:] if p.startswith("_") and p != "_core"]
            # A private module is its own package's: only its siblings import it.
            sibling = target.rsplit(".", 1)[0] == module.rsplit(".", 1)[0] or (
                target.rsplit(".", 1)[0] == module
            )
            if private and not sibling:
                wrong.append(f"{module} imports {target}")
            if name is not None and name.startswith("_") and target != module:
                wrong.append(f"{module} imports {target}.{name}")
    assert wrong == [], wrong


def _members(path: Path, cls: str) -> set[str]:
    """The methods and properties class ``cls`` of ``path`` defines (read, not imported)."""
    tree = ast.parse(path.read_text())
    node = next(n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == cls)
    return {f.name for f in node.body if isinstance(f, ast.FunctionDef)}


def test_a_transport_is_its_module_and_its_row_and_the_verbs_know_none() -> None:
    # ARCHITECTURE.md's steps for a robot transport: a Team in its own module and its row
    # in cli/transports.py; neither fly nor the verbs name a transport.
    protocol = _members(PACKAGE / "robots" / "team.py", "Team")
    assert {"robots", "lockstep", "poses", "send", "close"} <= protocol
    for module, team in [("ros_team.py", "RosTeam"), ("mavlink.py", "MavlinkTeam")]:
        missing = protocol - _members(PACKAGE / "robots" / module, team)
        assert missing == set(), f"{team} lacks {missing}"
    transport_names = {
        "RosTeam", "MavlinkTeam", "LinkOptions", "MavlinkOptions", "play_robots",
        "play_vehicles", "isinstance",
        *(f"physfield.robots.{m}" for m in ("ros_team", "mavlink", "standin", "link", "ros")),
    }  # fmt: skip
    for verbs in [PACKAGE / "cli" / "fly.py", PACKAGE / "robots" / "fly.py"]:
        used = set()
        for node in ast.walk(ast.parse(verbs.read_text())):
            if isinstance(node, ast.Name):
                used.add(node.id)
            elif isinstance(node, ast.Attribute):
                used.add(node.attr)
            elif isinstance(node, ast.ImportFrom):
                used |= {node.module or "", *(a.name for a in node.names)}
        named = sorted(used & transport_names)
        assert named == [], f"{verbs.name} names {named}: pick through cli/transports.py"
