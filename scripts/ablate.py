"""The ablations behind docs/evolution.md: each option of the field's reading and of
evolution, on and off, on validation seeds (``streams.VALIDATION``, never the benchmark's),
as markdown tables of the mean and 95% interval.

    python scripts/ablate.py reading            # the hand rule, read each way
    python scripts/ablate.py fields RUN ...     # evolved fields (run directories) on their worlds
        [--set KEY=VALUE]                       # with an option set on every world
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from typing import Any

import numpy as np

import physfield as pf
from physfield import streams
from physfield.genomes import genome_of, network_of, parse_source
from physfield.stats import describe

#: The hand rule the prototypes used: uncovered squares attract by what is left of them,
#: covered ones not at all.
RULE = {
    "controller.kind": "coverage-field",
    "controller.coverage_field.covered_weight": 0.0,
    "controller.coverage_field.uncovered_weight": -100.0,
    "controller.coverage_field.scale_uncovered": True,
}
SHARP = {"field.combine": "sharpened", "field.sharpness": 4.0}
FULL = {"field.speed": "full", "agents.noise": 0.2}
EVERY_STEP = {"policy.field_update_interval": 0.1}

#: Each row of the reading table: a label and its overrides on the world.
READINGS: list[tuple[str, dict[str, Any]]] = [
    ("force, 2 s (today's reading)", {**RULE}),
    ("force, 0.1 s", {**RULE, **EVERY_STEP}),
    ("force at full speed, 0.1 s", {**RULE, **EVERY_STEP, **FULL}),
    ("sharpened, 2 s", {**RULE, **SHARP, **FULL}),
    (
        "sharpened β = 1, full speed, 0.1 s",
        {**RULE, **SHARP, **FULL, **EVERY_STEP, "field.sharpness": 1.0},
    ),
    ("sharpened, scaled speed, 0.1 s", {**RULE, **SHARP, **EVERY_STEP, "agents.noise": 0.2}),
    ("**sharpened, full speed, 0.1 s**", {**RULE, **SHARP, **FULL, **EVERY_STEP}),
    ("  with noise ±0.5", {**RULE, **SHARP, **FULL, **EVERY_STEP, "agents.noise": 0.5}),
    ("  with the end game (0.8)", {**RULE, **SHARP, **FULL, **EVERY_STEP, "field.endgame": 0.8}),
    ("  with 0.5-s weights", {**RULE, **SHARP, **FULL, "policy.field_update_interval": 0.5}),
    ("frontier (reference)", {"controller.kind": "frontier"}),
]
WORLDS = [
    "coverage",
    "coverage-failures",
    "local",
    "maps",
    "rooms",
    "rooms-failures",
    "unknown-rooms",
    "office",
]


def cell(values: np.ndarray, fraction: bool = True) -> str:
    s = describe(values)
    lo, hi = s.get("ci95", [np.nan, np.nan])
    fmt = "{:.3f}" if fraction else "{:.0f}"
    return f"{fmt.format(s['mean'])} [{fmt.format(lo)}, {fmt.format(hi)}]"


def scores(cfg: pf.Config, seeds: list[int], genome: np.ndarray | None = None) -> np.ndarray:
    """Coverage fraction, time to 99%, worst and mean idleness, targets found (fraction)
    and the time to find them all of each seed's episode."""
    eps = [pf.simulate(cfg, genome, seed=s) for s in seeds]
    rows = []
    for e in eps:
        d = e.detection_metrics()
        rows.append(
            [
                e.coverage_fraction,
                e.time_to_99,
                e.idleness_worst,
                e.idleness_mean,
                d["found_fraction"],
                d["time_to_all"],
            ]
        )
    return np.array(rows)


def reading(seeds: list[int]) -> None:
    print(
        f"Coverage of the hand rule read each way, {len(seeds)} validation seeds; mean [95% CI]"
        " (time to 99% where the world's best reach it: never counts as twice the duration)"
    )
    print("\n| reading | " + " | ".join(WORLDS) + " |")
    print("|---|" + "---|" * len(WORLDS))
    for label, overrides in READINGS:
        row = []
        for world in WORLDS:
            v = scores(pf.Config.preset(world).with_overrides(overrides), seeds)
            text = cell(v[:, 0])
            if world in ("coverage", "coverage-failures", "local", "maps"):
                text += f"; {cell(v[:, 1], fraction=False)} s"
            row.append(text)
        print(f"| {label} | " + " | ".join(row) + " |")
        sys.stdout.flush()


def fields(seeds: list[int], runs: list[str], worlds: list[str], sets: dict[str, Any]) -> None:
    print(
        f"Evolved fields, {len(seeds)} validation seeds; coverage fraction, its mean over the"
        " worst quarter of seeds, time to 99% (patrol worlds: worst and mean idleness; target"
        " worlds: the fraction found and the time to find all)"
    )
    for run in runs:
        source = parse_source(run)
        for world in worlds:
            base = pf.Config.preset(world).with_overrides(sets)
            cfg = base.with_overrides({"controller.kind": "physfield", **network_of(source, base)})
            v = scores(cfg, seeds, genome_of(source))
            if cfg.targets.count:
                text = f"{cell(v[:, 4])} | {cell(v[:, 5], fraction=False)} s"
            elif world.startswith("patrol"):
                text = f"{cell(v[:, 2], fraction=False)} s | {cell(v[:, 3], fraction=False)} s"
            else:
                worst = np.sort(v[:, 0])[: max(1, len(seeds) // 4)].mean()
                text = f"{cell(v[:, 0])} | {worst:.3f} | {cell(v[:, 1], fraction=False)} s"
            print(f"| {run} | {world} | {text} |")
            sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("table", choices=["reading", "fields"])
    parser.add_argument("runs", nargs="*")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--worlds", default=",".join(WORLDS))
    parser.add_argument("--set", action="append", default=[], help="KEY=VALUE on every world")
    args = parser.parse_args()
    sets = {}
    for item in args.set:
        key, _, value = item.partition("=")
        sets[key] = tomllib.loads(f"v = {value}")["v"]
    seeds = [int(s) for s in streams.seeds(0, streams.VALIDATION, args.seeds)]
    if args.table == "reading":
        reading(seeds)
    else:
        fields(seeds, args.runs, args.worlds.split(","), sets)


if __name__ == "__main__":
    main()
