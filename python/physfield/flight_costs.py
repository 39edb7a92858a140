"""``physfield bench --flight``: what each flight section (docs/uavs.md) costs, an episode
with it against the same episode without it, measured interleaved on one core."""

from __future__ import annotations

import numpy as np

import physfield as pf
from physfield.bench import interleaved_medians

#: Each section as the figures turn it on: values a UAV study would use, scaled to the
#: paper's square.
SECTIONS: dict[str, dict[str, object]] = {
    "wind": {"wind.mean": [0.3, 0.1], "wind.sigma": 0.2, "wind.compensate": True},
    "fixed wing": {"airframe.kind": "fixed_wing", "airframe.min_speed": 0.5},
    "unicycle": {"airframe.kind": "unicycle"},
    "position noise": {"sensing.position.sigma": 0.3, "sensing.position.bias_sigma": 0.5},
}
#: Batteries of a minute with a base in a corner: the drain and the return rule every
#: step (an episode of 30 s sees agents turn home, not a swap).
SECTIONS["batteries"] = {
    "energy.capacity": 60.0,
    "energy.reserve": 5.0,
    "energy.bases": [[2.0, 2.0]],
}
#: The three a fixed-wing UAV study turns on together.
SECTIONS["wind, fixed wing and noise"] = {
    **SECTIONS["wind"],
    **SECTIONS["fixed wing"],
    **SECTIONS["position noise"],
}

#: The controllers the cost is measured for: the evolved field and a planner.
KINDS = ("physfield", "lawnmower")


def flight_cost_ratios(
    repeats: int = 21, seeds: tuple[int, ...] = tuple(range(1, 9))
) -> dict[tuple[str, str], tuple[float, float]]:
    """Per (controller, section of ``SECTIONS``), the median one-core cost of a
    ``paper-30s`` episode with the section on and of the same episode without it."""
    base = pf.Config.preset("paper-30s")
    genome = np.random.default_rng(5).standard_normal((1, pf.genome_size(base)))
    out = {}
    for kind in KINDS:
        plain = base.with_overrides({"controller.kind": kind})
        genes = genome if kind == "physfield" else None
        for name, overrides in SECTIONS.items():
            pair = (plain.with_overrides(overrides), plain)
            out[kind, name] = interleaved_medians(pair, genes, list(seeds), repeats)
    return out


def print_flight_figures() -> None:
    for (kind, name), (on, off) in flight_cost_ratios().items():
        print(
            f"paper-30s episode ({kind}), one core: {name} {on * 1e3:.2f} ms, without "
            f"{off * 1e3:.2f} ms ({on / off:.2f}x)"
        )
