"""The figures of docs/areas.md: on each shipped area, one episode (seed 0, the preset's
duration) of the field evolved on the area, PherPhys and the lawnmower, with the cells
each team covered and every agent's path.

    python scripts/area_figures.py --runs runs --out docs/figures

``--runs`` holds the runs ``physfield evolve --preset AREA-30s --out RUNS/AREA-30s`` wrote.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import physfield as pf
from physfield import plot
from physfield.rundir import RunDir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args()
    for area in ("office", "field", "search"):
        cfg = pf.Config.preset(area)
        genome = RunDir(args.runs / f"{area}-30s").best_genome()
        episodes = [
            pf.simulate(cfg, genome, 0),
            pf.simulate(cfg.with_overrides({"controller.kind": "pherphys"}), None, 0),
            pf.simulate(cfg.with_overrides({"controller.kind": "lawnmower"}), None, 0),
        ]
        titles = ["evolved field", "PherPhys", "lawnmower"]
        print(plot.map_gallery(episodes, args.out / f"areas_{area}", titles))


if __name__ == "__main__":
    main()
