"""The torch extra: PolicyNet equals the Rust network, exports reload, fit_genome fits."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf

torch = pytest.importorskip("torch")

from physfield.torch import PolicyNet, export_policy, fit_genome, sample_inputs  # noqa: E402


@pytest.mark.parametrize("hidden", [[3], [6, 4]])
def test_policynet_equals_policy_forward(hidden: list[int]) -> None:
    cfg = pf.Config.preset("paper").with_overrides({"policy.hidden": hidden})
    rng = np.random.default_rng(1)
    genome = rng.standard_normal(pf.genome_size(cfg)) * 2
    inputs = rng.uniform(-1, 1.5, (500, 4))
    net = PolicyNet.from_genome(cfg, genome)
    with torch.no_grad():
        ours = net(torch.from_numpy(inputs)).numpy()
    np.testing.assert_allclose(ours, pf.policy_forward(cfg, genome, inputs), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(net.to_genome(), genome)


def test_exported_artefacts_reload_and_agree(tmp_path: Path) -> None:
    cfg = pf.Config.preset("paper")
    genome = np.random.default_rng(2).standard_normal(19)
    program, weights = export_policy(cfg, genome, tmp_path / "policy.pt2")
    inputs = sample_inputs(37, seed=5)
    expected = pf.policy_forward(cfg, genome, inputs)

    # A fresh interpreter with plain torch, no physfield, loads the program.
    np.save(tmp_path / "x.npy", inputs)
    script = (
        "import sys, numpy as np, torch\n"
        "m = torch.export.load(sys.argv[1]).module()\n"
        "x = torch.from_numpy(np.load(sys.argv[2]))\n"
        "np.save(sys.argv[3], m(x).detach().numpy())\n"
    )
    out = tmp_path / "y.npy"
    subprocess.run(
        [sys.executable, "-I", "-c", script, str(program), str(tmp_path / "x.npy"), str(out)],
        check=True,
    )
    np.testing.assert_allclose(np.load(out), expected, rtol=0, atol=1e-12)

    # The JSON alone is enough to evaluate the network with NumPy.
    spec = json.loads(weights.read_text())
    h = inputs
    for layer in spec["layers"]:
        h = 1 / (1 + np.exp(-(h @ np.array(layer["weight_out_by_in"]).T + layer["bias"])))
    np.testing.assert_allclose(-100 + 200 * h[:, 0], expected, rtol=0, atol=1e-10)


def test_fit_genome_fits_a_decreasing_shape() -> None:
    cfg = pf.Config.preset("paper")

    def decreasing(x: np.ndarray) -> np.ndarray:
        return 80.0 - 200.0 * x[:, 0]  # repel near the team, attract far from it

    genome, rmse = fit_genome(cfg, decreasing)
    assert rmse < 5.0
    inputs = sample_inputs(300, seed=9)
    got = pf.policy_forward(cfg, genome, inputs)
    assert np.sqrt(np.mean((got - decreasing(inputs)) ** 2)) < 6.0
    # Monotone in the distance input, the others held fixed.
    sweep = np.column_stack(
        [np.linspace(0, 0.8, 50), np.zeros(50), np.full(50, 0.5), np.full(50, 0.5)]
    )
    assert np.all(np.diff(pf.policy_forward(cfg, genome, sweep)) < 0)


def test_cli_export_from_a_run(tmp_path: Path) -> None:
    from physfield.evolve import evolve

    cfg = pf.Config.preset("paper-30s").with_overrides(
        {
            "episode.duration": 5.0,
            "evolution.population": 4,
            "evolution.generations": 1,
            "evolution.test_seeds": 2,
        }
    )
    evolve(cfg, tmp_path / "run")
    out = tmp_path / "robot" / "policy.pt2"
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "export", str(tmp_path / "run"), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    with np.load(tmp_path / "run" / "best.npz") as best:
        genome = best["genome"]
    spec = json.loads(out.with_suffix(".json").read_text())
    np.testing.assert_array_equal(spec["genome"], genome)
    assert out.exists()


def test_coverage_inputs_flow_through_torch_fit_export_and_json(tmp_path: Path) -> None:
    from physfield.files import read_policy_json

    cfg = pf.Config.preset("coverage")
    d = len(cfg.policy.inputs)
    genome = np.random.default_rng(3).standard_normal(pf.genome_size(cfg))
    inputs = sample_inputs(200, seed=1, cfg=cfg)
    assert inputs.shape == (200, d)
    net = PolicyNet.from_genome(cfg, genome)
    with torch.no_grad():
        ours = net(torch.from_numpy(inputs)).numpy()
    np.testing.assert_allclose(ours, pf.policy_forward(cfg, genome, inputs), rtol=0, atol=1e-12)
    # Fit "repel where covered, attract where not" from the first input (covered).
    fitted, rmse = fit_genome(cfg, lambda x: np.where(x[:, 0] > 0.5, 90.0, -90.0), steps=300)
    assert fitted.shape == genome.shape and rmse < 40
    program, weights = export_policy(cfg, genome, tmp_path / "p.pt2")
    spec = json.loads(weights.read_text())
    assert [i.split(":")[0] for i in spec["inputs"]] == list(cfg.policy.inputs)
    np.testing.assert_array_equal(read_policy_json(weights), genome)
    module = torch.export.load(str(program)).module()
    got = module(torch.from_numpy(inputs)).detach().numpy()
    np.testing.assert_allclose(got, pf.policy_forward(cfg, genome, inputs), rtol=0, atol=1e-12)


def test_a_rooms_genome_exports_with_its_weight_range(tmp_path: Path) -> None:
    """The floor-plan presets' network spans [-100, 0]: torch, the JSON and the core agree."""
    cfg = pf.Config.preset("rooms")
    genome = np.random.default_rng(4).standard_normal(pf.genome_size(cfg)) * 2
    inputs = np.random.default_rng(5).uniform(0, 1, (50, len(cfg.policy.inputs)))
    expected = pf.policy_forward(cfg, genome, inputs)
    assert expected.max() <= 0
    with torch.no_grad():
        ours = PolicyNet.from_genome(cfg, genome)(torch.from_numpy(inputs)).numpy()
    np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-12)
    _, weights = export_policy(cfg, genome, tmp_path / "policy.pt2")
    spec = json.loads(weights.read_text())
    assert spec["output"] == "new_weight = -100 + 100 * y"
    fitted, rmse = fit_genome(cfg, lambda x: -100 * (1 - x[:, 0]))
    assert rmse < 5 and pf.policy_forward(cfg, fitted, inputs).max() <= 0
