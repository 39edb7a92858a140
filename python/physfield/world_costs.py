"""``physfield bench --worlds``: what an agent-minute costs in every benchmark world, and
where the time goes, stage by stage, from counters inside the core (``_core.profile_episode``:
Rapier, the policy's updates, the field at the agents, the rest of the controller,
coverage, sensing and beliefs). One core, each controller's median over a few episodes of
the world; a JSON file, and the ratio of each figure to a saved one (``--against``), so a
regression shows (docs/performance.md#benchmark-worlds)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from physfield import _core, streams
from physfield.benchmark.suite import load_world, select
from physfield.compare import ControllerSpec
from physfield.config import Config
from physfield.episode import atomic_write

__all__ = ["compared", "measure", "print_table", "world_costs"]

#: The controllers timed in each world: its evolved field, and the planner it is judged by.
PLANNERS = ("frontier", "greedy-search")


def measure(cfg: Config, genome: np.ndarray | None, seeds: list[int]) -> dict[str, Any]:
    """One controller's median episode on one core: ms per agent-minute flown (an episode
    that stops once every target is found counts the minutes to then), and each stage's
    share of the episode (what no stage counts is the rest of the loop)."""
    runs = []
    for seed in seeds:
        total, flown, stages = _core.profile_episode(cfg.core(), genome, seed)
        runs.append((total / flown, total, dict(stages)))
    per_second, total, stages = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
    shares = {name: seconds / total for name, seconds in stages.items()}
    shares["rest"] = max(0.0, 1.0 - sum(shares.values()))
    return {
        "ms_per_agent_minute": 1e3 * per_second * 60.0 / cfg.agents.count,
        "episode_ms": 1e3 * total,
        "shares": shares,
    }


def _timed(exp_controllers: list[ControllerSpec], has_targets: bool) -> list[ControllerSpec]:
    planner = PLANNERS[1] if has_targets else PLANNERS[0]
    field = exp_controllers[0]
    return [field, *(s for s in exp_controllers if s.kind == planner)]


def world_costs(names: list[str] | None = None, repeats: int = 3) -> dict[str, Any]:
    """Every benchmark world's cost (the full suite's, or ``names``'): per world, its
    evolved field and its planner, each measured by ``measure``."""
    seeds = [int(s) for s in streams.seeds(0, streams.BENCHMARK, repeats)]
    out: dict[str, Any] = {}
    for world in select(names, quick=False):
        exp = load_world(world, None, False, [])
        cfg = next(iter(exp.configs.values()))
        out[world.name] = {}
        for spec in _timed(exp.controllers, cfg.targets.count > 0):
            own = cfg.with_overrides({"controller.kind": spec.kind, **dict(spec.overrides)})
            out[world.name][spec.label] = measure(own, spec.genome, seeds)
    return out


def compared(now: dict[str, Any], before: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Each world and controller's cost now over the saved one (where both have it)."""
    return {
        world: {
            label: m["ms_per_agent_minute"] / before[world][label]["ms_per_agent_minute"]
            for label, m in by.items()
            if label in before.get(world, {})
        }
        for world, by in now.items()
    }


def print_table(
    costs: dict[str, Any], against: dict[str, Any] | None, json_out: Path | None
) -> None:
    """The table, the ratio to the square's evolved field, and (with ``against``) to a
    saved run; ``json_out`` gets the figures."""
    square = costs.get("square", {}).get("evolved field", {}).get("ms_per_agent_minute")
    ratios = compared(costs, against) if against is not None else {}
    stages = ["rapier", "policy", "field", "controller", "coverage", "sensing", "rest"]
    print(
        "| world | controller | ms per agent-minute | × the square | "
        + " | ".join(stages)
        + (" | × saved |" if against else " |")
    )
    print("|---|---|---|---|" + "---|" * len(stages) + ("---|" if against else ""))
    for world, by in costs.items():
        for label, m in by.items():
            times = f"{m['ms_per_agent_minute'] / square:.1f}×" if square else "—"
            shares = " | ".join(f"{100 * m['shares'][s]:.0f}%" for s in stages)
            row = f"| {world} | {label} | {m['ms_per_agent_minute']:.2f} | {times} | {shares} |"
            if against is not None:
                ratio = ratios.get(world, {}).get(label)
                row += f" {ratio:.2f}× |" if ratio is not None else " — |"
            print(row)
    if json_out is not None:
        text = json.dumps(costs, indent=1).encode()
        atomic_write(json_out, lambda f: f.write(text))
        print(f"wrote {json_out}")
