"""Writes the shipped example areas (python/physfield/presets/areas/), made by us:

- field.geojson: an L-shaped field of 2 ha with a pond, in WGS84 longitude and latitude;
- office.yaml + office.pgm: an office floor as a ROS map_server map (rooms, corridor, doors);
- search.geojson: a 1 km² search area with a no-fly zone, in metres.

Run it to rebuild them (``python scripts/make_areas.py``); the files are committed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from PIL import Image

OUT = Path(__file__).resolve().parent.parent / "python" / "physfield" / "presets" / "areas"

# Metres to degrees near the field (a farm at 52.1° N, 5.1° E).
LAT0, LON0 = 52.1, 5.1
M_PER_DEG_LAT = 111_250.0
M_PER_DEG_LON = 111_320.0 * math.cos(math.radians(LAT0))


def lonlat(x: float, y: float) -> list[float]:
    return [round(LON0 + x / M_PER_DEG_LON, 9), round(LAT0 + y / M_PER_DEG_LAT, 9)]


def ring(points: list[tuple[float, float]]) -> list[list[float]]:
    return [lonlat(x, y) for x, y in [*points, points[0]]]


def field() -> dict[str, object]:
    # 200 m × 140 m less a 100 m × 80 m corner: 20 000 m²; a pond of about 700 m² in it.
    outline = [(0, 0), (200, 0), (200, 60), (100, 60), (100, 140), (0, 140)]
    pond = [
        (45 + 18 * math.cos(a), 40 + 12 * math.sin(a))
        for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)
    ]
    geometry = {"type": "Polygon", "coordinates": [ring(outline), ring(pond[::-1])]}
    return {
        "type": "Feature",
        "properties": {"name": "L-shaped field with a pond"},
        "geometry": geometry,
    }


def search() -> dict[str, object]:
    # 1 km × 1 km, less a no-fly zone of 200 m × 150 m around a mast.
    outline = [[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]]
    no_fly = [[550, 300], [550, 450], [750, 450], [750, 300], [550, 300]]
    geometry = {"type": "Polygon", "coordinates": [outline, no_fly]}
    return {
        "type": "Feature",
        "properties": {"name": "search area with a no-fly zone"},
        "geometry": geometry,
    }


def office(resolution: float = 0.05) -> np.ndarray:
    """30 m × 20 m: four rooms off a 3 m corridor, 1.6 m doors; walls 0.2 m (white free,
    black occupied, grey unknown outside the building)."""
    w, h = int(30 / resolution), int(20 / resolution)
    img = np.full((h, w), 254, np.uint8)
    wall = int(0.2 / resolution)

    def block(x0: float, y0: float, x1: float, y1: float, value: int = 0) -> None:
        # (x, y) in metres from the lower-left; image row 0 is the top.
        c0, c1 = int(x0 / resolution), int(x1 / resolution)
        r0, r1 = h - int(y1 / resolution), h - int(y0 / resolution)
        img[r0:r1, c0:c1] = value

    img[:wall, :] = img[-wall:, :] = 0
    img[:, :wall] = img[:, -wall:] = 0
    for y in (8.0, 11.8):  # the corridor's walls, 3.6 m apart
        block(0, y, 30, y + 0.2)
    for x in (10, 20):  # walls between rooms
        block(x, 0, x + 0.2, 8.0)
        block(x, 12.0, x + 0.2, 20)
    for x in (4, 14, 24):  # doors, 1.6 m, from every room to the corridor
        block(x, 8.0, x + 1.6, 8.2, 254)
        block(x, 11.8, x + 1.6, 12.0, 254)
    block(24, 14, 29.8, 19.8, 205)  # a store room that was never mapped: unknown
    return img


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "field.geojson").write_text(json.dumps(field(), indent=1) + "\n")
    (OUT / "search.geojson").write_text(json.dumps(search(), indent=1) + "\n")
    Image.fromarray(office()).save(OUT / "office.pgm")
    (OUT / "office.yaml").write_text(
        "image: office.pgm\nresolution: 0.05\norigin: [-12.0, 4.5, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
    )
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
