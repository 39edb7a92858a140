"""``make genomes``: evolves every shipped recipe again (``physfield evolve --preset
RECIPE``) and writes its best genome into ``python/physfield/genomes/RECIPE.json``
(docs/benchmark.md#shipped-fields). Runs are deterministic, so an unchanged recipe gives
the same file bit for bit; a run directory kept in ``--runs`` is reused (resumed).

    python scripts/ship_genomes.py                    # every recipe in genomes/index.toml
    python scripts/ship_genomes.py --recipes rooms    # only these
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from physfield.config import Config
from physfield.episode import atomic_write
from physfield.evolve import evolve
from physfield.genomes import shipped_recipes, shipped_record

GENOMES = Path(__file__).resolve().parents[1] / "python" / "physfield" / "genomes"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recipes", default=None, help="comma-separated (default: all)")
    parser.add_argument("--runs", type=Path, default=Path("runs/shipped"))
    args = parser.parse_args()
    recipes = args.recipes.split(",") if args.recipes else list(shipped_recipes())
    for recipe in recipes:
        run = args.runs / recipe
        started = time.perf_counter()
        cfg = Config.preset(recipe)
        evolve(cfg, run, resume=(run / "checkpoint.npz").exists())
        record = shipped_record(recipe, run)
        text = (json.dumps(record, indent=1) + "\n").encode()
        atomic_write(GENOMES / f"{recipe}.json", lambda f, text=text: f.write(text))
        print(f"{recipe}: fitness {record['fitness']:.4g}, {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
