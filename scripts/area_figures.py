"""The figures of docs/areas.md: on each shipped area, one episode (seed 0, the preset's
duration) of the evolved field, PherPhys and the lawnmower, with the cells each team
covered and every agent's path. The field is the one evolved on the area (``AREA-30s``),
but in the office, whose world is the floor plans', the one evolved on floor plans
(``rooms-30s``); there PherPhys flies at its own best ring, as in the rooms experiment.

    python scripts/area_figures.py --runs runs --out docs/figures [--areas office]

``--runs`` holds the runs ``physfield evolve --preset NAME --out RUNS/NAME`` wrote.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import physfield as pf
from physfield import plot
from physfield.experiments.rooms import PHERPHYS_OWN
from physfield.rundir import RunDir

RUNS = {"office": "rooms-30s", "field": "field-30s", "search": "search-30s"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    parser.add_argument("--areas", default=",".join(RUNS), help="comma-separated")
    args = parser.parse_args()
    for area in args.areas.split(","):
        cfg = pf.Config.preset(area)
        genome = RunDir(args.runs / RUNS[area]).best_genome()
        pherphys = {"controller.kind": "pherphys"}
        if area == "office":
            pherphys.update(PHERPHYS_OWN)
        episodes = [
            pf.simulate(cfg, genome, 0),
            pf.simulate(cfg.with_overrides(pherphys), None, 0),
            pf.simulate(cfg.with_overrides({"controller.kind": "lawnmower"}), None, 0),
        ]
        titles = ["evolved field", "PherPhys", "lawnmower"]
        print(plot.map_gallery(episodes, args.out / f"areas_{area}", titles))


if __name__ == "__main__":
    main()
