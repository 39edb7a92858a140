"""The policy network (docs/model.md, "Policy"): layout, forward pass, weight bounds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import physfield as pf


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def reference_forward(genome: np.ndarray, inputs: np.ndarray, hidden: list[int]) -> np.ndarray:
    sizes = [4, *hidden, 1]
    h, at = inputs, 0
    for n_in, n_out in itertools.pairwise(sizes):
        w = genome[at : at + n_in * n_out].reshape(n_in, n_out)
        at += n_in * n_out
        b = genome[at : at + n_out]
        at += n_out
        h = sigmoid(h @ w + b)
    return -100.0 + 200.0 * h[:, 0]


def test_default_genome_size_is_19() -> None:
    assert pf.genome_size(pf.Config.preset("paper")) == 19


@pytest.mark.parametrize("hidden", [[3], [], [5, 2]])
def test_forward_matches_numpy_reference(hidden: list[int]) -> None:
    cfg = pf.Config.preset("paper").with_overrides({"policy.hidden": hidden})
    rng = np.random.default_rng(len(hidden))
    genome = rng.standard_normal(pf.genome_size(cfg))
    inputs = rng.uniform(-1, 1, (200, 4))
    np.testing.assert_allclose(
        pf.policy_forward(cfg, genome, inputs),
        reference_forward(genome, inputs, hidden),
        rtol=0,
        atol=1e-12,
    )


def test_weights_always_within_bounds() -> None:
    cfg = pf.Config.preset("paper")
    genome = np.full(19, 50.0)
    out = pf.policy_forward(cfg, genome, np.full((3, 4), 10.0))
    assert np.all((out >= -100) & (out <= 100))


def test_wrong_genome_length_names_the_genome() -> None:
    with pytest.raises(pf.InputError, match="genome: has 18 genes"):
        pf.policy_forward(pf.Config.preset("paper"), np.zeros(18), np.zeros((1, 4)))


def test_wrong_input_columns_are_rejected() -> None:
    with pytest.raises(pf.InputError, match="inputs"):
        pf.policy_forward(pf.Config.preset("paper"), np.zeros(19), np.zeros((2, 3)))
