"""Genomes shipped with the package: each reproduced by its recipe bit for bit, each the
field its presets fly when no genome is named, and ``shipped:RECIPE`` wherever a genome is
read; a recipe that does not ship is one line naming the flag."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.evolve import evolve
from physfield.genomes import shipped, shipped_for, shipped_recipes
from physfield.rundir import RunDir


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True
    )


def cost(recipe: str) -> float:
    """What evolving a recipe costs, roughly: agent-seconds simulated, by the cells sensed."""
    cfg = pf.Config.preset(recipe)
    e, cells = cfg.evolution, (cfg.area.width * cfg.area.height) / cfg.coverage.cell**2
    episodes = e.population * e.generations * e.episodes_per_eval
    return episodes * cfg.episode.duration * cfg.agents.count * max(1.0, cells / 400)


CHEAPEST = sorted(shipped_recipes(), key=cost)[:2]


@pytest.mark.parametrize("recipe", CHEAPEST)
def test_the_cheapest_recipes_evolve_again_into_their_shipped_genomes_bit_for_bit(
    tmp_path: Path, recipe: str
) -> None:
    evolve(pf.Config.preset(recipe), tmp_path / recipe)
    again = RunDir(tmp_path / recipe).best_genome()
    assert again.tobytes() == shipped(recipe).genome.tobytes()


def test_each_preset_is_served_by_one_genome_at_most_and_each_fits_its_network() -> None:
    served = [p for r in shipped_recipes() for p in shipped(r).serves]
    assert len(served) == len(set(served)) and set(served) <= set(pf.presets())
    for recipe in shipped_recipes():
        genome = shipped(recipe)
        assert recipe in genome.serves and shipped_for(recipe) is genome
        assert len(genome.genome) == pf.genome_size(genome.config()), recipe
    assert shipped_for("paper") is None and shipped_for("paper-30s") is None  # frozen


def test_simulate_flies_the_presets_shipped_field_unless_told_otherwise(tmp_path: Path) -> None:
    result = cli("simulate", "--preset", "patrol", "--seed", "2", "--out", str(tmp_path / "a"))
    assert result.returncode == 0, result.stderr
    assert "shipped:patrol" in result.stdout
    ep = pf.Episode.load(tmp_path / "a")
    genome = shipped("patrol")
    direct = pf.simulate(genome.config(), genome.genome, seed=2)
    assert ep.coverage_m2 == direct.coverage_m2 and np.array_equal(ep.trajectory, direct.trajectory)
    # The paper's presets keep their static field, and any kind flies with --controller.
    paper = cli("simulate", "--preset", "paper", "--out", str(tmp_path / "b"))
    assert paper.returncode == 0 and "static field" in paper.stdout, paper.stderr
    mower = cli(
        "simulate",
        "--preset",
        "patrol",
        "--controller",
        "cyclic-patrol",
        "--out",
        str(tmp_path / "c"),
    )
    assert mower.returncode == 0 and "cyclic-patrol" in mower.stdout, mower.stderr
    assert pf.Episode.load(tmp_path / "c").config.controller.kind == "cyclic-patrol"
    named = cli(
        "simulate",
        "--preset",
        "coverage",
        "--genome",
        "shipped:patrol",
        "--out",
        str(tmp_path / "d"),
    )
    assert named.returncode == 0 and "shipped:patrol" in named.stdout, named.stderr


@pytest.mark.parametrize("verb", ["simulate", "compare", "fly"])
def test_a_recipe_that_does_not_ship_is_one_line_naming_the_flag(tmp_path: Path, verb: str) -> None:
    args = ["--genome", "shipped:attic"]
    if verb == "compare":
        args = ["--controllers", "physfield:shipped:attic"]
    result = cli(verb, *args, "--out", str(tmp_path / "out"))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "shipped:attic" in lines[0] and "ships" in lines[0], lines
    assert ("--genome" if verb != "compare" else "--controllers") in lines[0]
    assert not (tmp_path / "out").exists()


def test_compare_runs_the_shipped_field_and_leaves_out_what_does_not_apply(
    tmp_path: Path,
) -> None:
    result = cli(
        "compare",
        "--preset",
        "coverage",
        "--seeds",
        "2",
        "--sensor-radius",
        "0",
        "--set",
        "episode.duration=10",
        "--out",
        str(tmp_path / "a"),
    )
    assert result.returncode == 0, result.stderr
    header, _, first = (tmp_path / "a" / "compare.md").read_text().splitlines()[2:5]
    assert first.startswith("| physfield:shipped:coverage |"), first
    assert "messages" not in header and "found_fraction" not in header
    assert "cyclic-patrol" in (tmp_path / "a" / "compare.md").read_text()
    local = cli(
        "compare",
        "--preset",
        "local",
        "--seeds",
        "2",
        "--sensor-radius",
        "0",
        "--set",
        "episode.duration=5",
        "--controllers",
        "stico",
        "--out",
        str(tmp_path / "b"),
    )
    assert local.returncode == 0, local.stderr
    assert "message_bytes" in (tmp_path / "b" / "compare.md").read_text()
