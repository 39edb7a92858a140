"""The field kernel F(p) (docs/model.md, eq. 2), against closed forms and the gradient."""

from __future__ import annotations

import numpy as np
import pytest

import physfield as pf


def potential(p: np.ndarray, generators: np.ndarray, weights: np.ndarray, k: float) -> float:
    d2 = ((p - generators) ** 2).sum(axis=1)
    return float((k * weights / (d2 + 1.0)).sum())


def test_hand_computed_cases() -> None:
    # One generator at the origin, agent at (1, 2): |p-g|^2 + 1 = 6, F = 2kw (1, 2) / 36.
    f = pf.field_force([[1.0, 2.0]], [[0.0, 0.0]], [3.0], k=0.5)
    np.testing.assert_allclose(f, [[3.0 / 36.0, 6.0 / 36.0]], rtol=1e-15)
    # Two equal generators symmetric about the agent cancel exactly.
    f = pf.field_force([[0.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]], [5.0, 5.0])
    np.testing.assert_array_equal(f, [[0.0, 0.0]])
    # An agent on top of a generator feels nothing from it.
    f = pf.field_force([[4.0, 4.0]], [[4.0, 4.0]], [100.0])
    np.testing.assert_array_equal(f, [[0.0, 0.0]])


def test_sign_positive_repels_negative_attracts() -> None:
    push = pf.field_force([[1.0, 0.0]], [[0.0, 0.0]], [10.0])
    pull = pf.field_force([[1.0, 0.0]], [[0.0, 0.0]], [-10.0])
    assert push[0, 0] > 0 > pull[0, 0]


def test_equals_negative_finite_difference_gradient() -> None:
    rng = np.random.default_rng(5)
    generators = rng.uniform(-1, 21, (484, 2))
    weights = rng.uniform(-100, 100, 484)
    agents = rng.uniform(0, 20, (7, 2))
    f = pf.field_force(agents, generators, weights, k=1.3)
    h = 1e-6
    for i, p in enumerate(agents):
        for axis in range(2):
            step = np.zeros(2)
            step[axis] = h
            up = potential(p + step, generators, weights, 1.3)
            down = potential(p - step, generators, weights, 1.3)
            grad = (up - down) / (2 * h)
            assert f[i, axis] == pytest.approx(-grad, rel=1e-6, abs=1e-6)


def test_matches_numpy_reference_on_many_agents() -> None:
    rng = np.random.default_rng(9)
    generators = rng.uniform(0, 20, (333, 2))
    weights = rng.uniform(-100, 100, 333)
    agents = rng.uniform(0, 20, (50, 2))
    d = agents[:, None, :] - generators[None, :, :]
    q = (d**2).sum(axis=2) + 1.0
    reference = (2.0 * weights[None, :, None] * d / q[:, :, None] ** 2).sum(axis=1)
    np.testing.assert_allclose(pf.field_force(agents, generators, weights), reference, rtol=1e-11)


def test_accepts_lists_and_integer_arrays() -> None:
    f = pf.field_force(np.array([[1, 2]]), [[0, 0]], np.array([3]))
    assert f.dtype == np.float64 and f.shape == (1, 2)
