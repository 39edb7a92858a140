"""Bad input raises a clear Python exception naming the argument; nothing crashes."""

from __future__ import annotations

import numpy as np
import pytest

import physfield as pf

CFG = pf.Config.preset("paper-30s")


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: pf.field_force([[np.nan, 0.0]], [[0.0, 0.0]], [1.0]), "agents: element 0 is NaN"),
        (lambda: pf.field_force([[0.0, 0.0]], [[0.0, 0.0]], [np.inf]), "weights: element 0"),
        (lambda: pf.field_force([[0.0, 0.0, 1.0]], [[0.0, 0.0]], [1.0]), r"agents: .*\(n, 2\)"),
        (lambda: pf.field_force([0.0, 0.0], [[0.0, 0.0]], [1.0]), "agents: must be 2-dim"),
        (lambda: pf.field_force([["a", "b"]], [[0.0, 0.0]], [1.0]), "agents: cannot be read"),
        (lambda: pf.simulate(CFG, np.zeros(18)), "genome: has 18 genes"),
        (lambda: pf.simulate(CFG, np.full(19, np.nan)), "genome: element 0 is NaN"),
        (lambda: pf.simulate(CFG, None, seed=-1), r"seed: must be in \[0"),
        (lambda: pf.simulate(CFG, None, seed=1.5), "seed: must be integers"),
        (lambda: pf.evaluate(CFG, np.zeros((2, 5)), [1]), r"genomes: .*\(n, 19\)"),
        (lambda: pf.evaluate(CFG, np.zeros(19), [1]), "genomes: must be 2-dim"),
        (lambda: pf.evaluate(CFG, np.zeros((1, 19)), [[1]]), "seeds: must be 1-dim"),
        (lambda: pf.evaluate(CFG, np.zeros((1, 19)), [1], threads=0), "threads"),
        (lambda: pf.simulate("paper", None), "cfg: must be a physfield.Config"),
    ],
)
def test_bad_input_is_a_clear_error(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(pf.PhysFieldError, match=message):
        call()


def test_bad_configs_and_inputs_are_caught_as_value_errors() -> None:
    # Code that guards a call with ``except ValueError`` catches PhysField's bad input too.
    with pytest.raises(ValueError, match=r"agents\.count"):
        CFG.with_overrides({"agents.count": 0})
    with pytest.raises(ValueError, match="genomes"):
        pf.evaluate(CFG, np.zeros((1, 5)), [1])


def test_nan_genome_in_population_is_named_by_row() -> None:
    genomes = np.zeros((3, 19))
    genomes[2, 4] = np.nan
    with pytest.raises(pf.InputError, match=r"genomes\[2\]: element 4 is NaN"):
        pf.evaluate(CFG, genomes, [0])


def test_unplaceable_team_is_a_config_error() -> None:
    cfg = CFG.with_overrides({"agents.count": 5000})
    with pytest.raises(pf.ConfigError, match=r"agents\.count: cannot place"):
        pf.simulate(cfg, None)
