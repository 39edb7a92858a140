"""The controller registry: every kind the core runs is registered once, and every tool
(configs, compare, the experiment files, the CLI's help, the docs) offers exactly those."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield import _core
from physfield.cli.compare import ALL_CONTROLLERS
from physfield.compare import baseline_specs, parse_controllers
from physfield.registry import controller, kinds, markdown_table

ROOT = Path(__file__).resolve().parents[1]


def test_every_kind_the_core_accepts_is_registered_and_no_other() -> None:
    registered = kinds()
    assert len(set(registered)) == len(registered) and "physfield" in registered
    defaults = json.loads(_core.default_config())
    for kind in registered:
        targets = {"targets": {"count": 2}} if controller(kind).needs_targets else {}
        _core.CoreConfig(json.dumps(defaults | {"controller": {"kind": kind}} | targets))
    # The core refuses a kind it does not register, and so does the pydantic config.
    with pytest.raises(pf.ConfigError, match="unknown variant"):
        _core.CoreConfig(json.dumps(defaults | {"controller": {"kind": "lawnmover"}}))
    with pytest.raises(pf.ConfigError, match=r"controller\.kind.*'frontier'"):
        pf.Config.from_dict({"controller": {"kind": "lawnmover"}})


def test_each_config_section_belongs_to_a_registered_kind() -> None:
    sections = {c.section for c in pf.controllers() if c.section}
    defaults = json.loads(_core.default_config())["controller"]
    assert set(defaults) - {"kind"} == sections
    assert set(pf.Config().controller.model_dump()) - {"kind"} == sections
    for info in pf.controllers():
        if info.replans:
            assert info.replan_key is not None and info.section is not None
            assert defaults[info.section]["replan"] is False


def test_compare_offers_exactly_the_registry(tmp_path: Path) -> None:
    genome = tmp_path / "g.npy"
    np.save(genome, np.zeros(19))
    specs = parse_controllers(
        ",".join(f"{k}:{genome}" if controller(k).needs_genome else k for k in kinds())
    )
    assert [s.kind for s in specs] == list(kinds())
    with pytest.raises(pf.ArgumentError, match="unknown, choose from") as err:
        parse_controllers("lawnmover")
    assert str(list(kinds())) in str(err.value)
    # The default runs every kind that needs no genome; the help names the one that does.
    assert ALL_CONTROLLERS.split(",") == [c.kind for c in pf.controllers() if not c.needs_genome]
    help_text = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "compare", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "physfield:FILE_OR_RUN" in " ".join(help_text.split())


def test_a_replanning_controller_runs_with_and_without_replanning() -> None:
    specs = baseline_specs(["pherphys", "lawnmower"])
    assert [(s.label, s.overrides) for s in specs] == [
        ("pherphys", ()),
        ("lawnmower", ()),
        ("lawnmower (replan)", (("controller.lawnmower.replan", True),)),
    ]
    with pytest.raises(pf.ArgumentError, match="needs a genome"):
        baseline_specs(["physfield"])
    with pytest.raises(KeyError, match="not a controller kind"):
        baseline_specs(["lawnmover"])


def test_the_baselines_page_holds_the_registry_table() -> None:
    assert markdown_table() in (ROOT / "docs" / "baselines.md").read_text()
