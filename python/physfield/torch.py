"""Optional torch integration (``pip install physfield[torch]``); the core never imports it.

- ``PolicyNet``: the field policy as a ``torch.nn.Module``, equal to the Rust network.
- ``fit_genome``: fits a genome whose network approximates a designed target response.
- ``export_policy``: a ``torch.export`` artefact a robot stack loads without physfield,
  and a plain JSON of the weights for robots without torch.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from physfield.config import Config
from physfield.episode import atomic_write
from physfield.files import POLICY_FORMAT
from physfield.inputs import INPUTS

__all__ = ["PolicyNet", "export_policy", "fit_genome", "sample_inputs"]


class PolicyNet(torch.nn.Module):
    """inputs → hidden… → 1, sigmoid on every layer, output lo + (hi − lo)·σ (float64;
    ``weight_range`` (lo, hi), the paper's −100 + 200·σ by default)."""

    def __init__(
        self,
        hidden: Sequence[int] = (3,),
        inputs: int = 4,
        weight_range: Sequence[float] = (-100.0, 100.0),
    ) -> None:
        super().__init__()
        sizes = [inputs, *hidden, 1]
        self.layers = torch.nn.ModuleList(
            torch.nn.Linear(a, b, dtype=torch.float64) for a, b in itertools.pairwise(sizes)
        )
        self.low, self.span = float(weight_range[0]), float(weight_range[1] - weight_range[0])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            x = torch.sigmoid(layer(x))
        return self.low + self.span * x[..., 0]

    @classmethod
    def from_genome(cls, cfg: Config, genome: np.ndarray | Sequence[float]) -> PolicyNet:
        """The network of a genome in the layout of docs/model.md: per layer W (inputs × outputs,
        row-major), then b."""
        genes = np.asarray(genome, dtype=np.float64)
        net = cls(cfg.policy.hidden, len(cfg.policy.inputs), cfg.policy.weight_range)
        expected = sum(layer.weight.numel() + layer.bias.numel() for layer in net.layers)
        if genes.shape != (expected,):
            raise ValueError(f"genome: has shape {genes.shape}, the network needs ({expected},)")
        at = 0
        with torch.no_grad():
            for layer in net.layers:
                n_out, n_in = layer.weight.shape
                w = genes[at : at + n_in * n_out].reshape(n_in, n_out)
                at += n_in * n_out
                layer.weight.copy_(torch.from_numpy(w.T.copy()))
                layer.bias.copy_(torch.from_numpy(genes[at : at + n_out].copy()))
                at += n_out
        return net

    def to_genome(self) -> np.ndarray:
        """The genome of this network, inverse of ``from_genome``."""
        parts = []
        for layer in self.layers:
            parts.append(layer.weight.detach().cpu().numpy().T.ravel())
            parts.append(layer.bias.detach().cpu().numpy())
        return np.concatenate(parts).astype(np.float64)


def sample_inputs(count: int, seed: int = 0, cfg: Config | None = None) -> np.ndarray:
    """Network inputs spread over the range each takes in an episode (``cfg``'s inputs; the
    paper's four without one: mean distance over the diagonal in [0, 0.8], previous weight
    in [-1, 1], position in [0, 1]²)."""
    from physfield.inputs import sample_inputs as sample

    return sample(cfg or Config(), count, seed)


def fit_genome(
    cfg: Config,
    target: Callable[[np.ndarray], np.ndarray],
    steps: int = 1500,
    samples: int = 2048,
    learning_rate: float = 0.05,
    seed: int = 0,
) -> tuple[np.ndarray, float]:
    """A genome whose network output approximates ``target(inputs)`` (new weights within
    ``policy.weight_range`` for input rows (M, len(inputs))), fitted by Adam on the mean
    squared error.

    Returns the genome and the root-mean-square error of the fit, in weight units.
    """
    x_np = sample_inputs(samples, seed, cfg)
    y_np = np.asarray(target(x_np), dtype=np.float64)
    if y_np.shape != (samples,):
        raise ValueError(f"target: must return shape ({samples},), got {y_np.shape}")
    torch.manual_seed(seed)
    net = PolicyNet(cfg.policy.hidden, len(cfg.policy.inputs), cfg.policy.weight_range)
    x, y = torch.from_numpy(x_np), torch.from_numpy(np.clip(y_np, *cfg.policy.weight_range))
    optimizer = torch.optim.Adam(net.parameters(), lr=learning_rate)
    for _ in range(steps):
        optimizer.zero_grad()
        loss = torch.mean(((net(x) - y) / 100.0) ** 2)
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        rmse = float(torch.sqrt(torch.mean((net(x) - y) ** 2)))
    return net.to_genome(), rmse


def policy_json(cfg: Config, genome: np.ndarray) -> dict[str, Any]:
    """The weights with their layout, for robots without torch."""
    net = PolicyNet.from_genome(cfg, genome)
    return {
        "format": POLICY_FORMAT,
        "inputs": [f"{name}: {INPUTS[name].description}" for name in cfg.policy.inputs],
        "activation": "sigmoid after every layer",
        "output": f"new_weight = {net.low:g} + {net.span:g} * y",
        "layers": [
            {
                "weight_out_by_in": layer.weight.detach().numpy().tolist(),
                "bias": layer.bias.detach().numpy().tolist(),
            }
            for layer in net.layers
        ],
        "genome": [float(g) for g in genome],
        "field_update_interval": cfg.policy.field_update_interval,
    }


def export_policy(cfg: Config, genome: np.ndarray, out: str | Path) -> tuple[Path, Path]:
    """Writes ``out`` (a ``torch.export`` program: ``torch.export.load(out).module()``
    maps (M, len(inputs)) float64 inputs to (M,) new weights) and ``out`` with suffix
    ``.json``."""
    out = Path(out)
    net = PolicyNet.from_genome(cfg, genome).eval()
    batch = torch.export.Dim("batch", min=1)
    example = (torch.from_numpy(sample_inputs(4, cfg=cfg)),)
    program = torch.export.export(net, example, dynamic_shapes=({0: batch},))
    atomic_write(out, lambda f: torch.export.save(program, f))
    json_path = out.with_suffix(".json")
    text = json.dumps(policy_json(cfg, genome), indent=2).encode()
    atomic_write(json_path, lambda f: f.write(text))
    return out, json_path
