"""Real areas: a GeoJSON outline (``area.shape``) or a ROS occupancy map
(``area.occupancy``) turned into what the core simulates, a rectangle and obstacles.

An outline's bounding box becomes the area, translated so its lower-left corner is the
origin; the parts of the box outside the outline, and the outline's holes, become polygon
obstacles (Rapier polylines along their rings, cells inside them not coverable, border
generators along their rings). An occupancy map's extent becomes the area; its occupied and
unknown cells become boxes, merged row runs stacked into as few rectangles as the greedy
merge finds. Every fault is one ``FileFormatError`` line naming the file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from physfield.files import FileFormatError, read_text

__all__ = ["Area", "enu", "load_occupancy", "load_shape", "merge_rectangles"]

#: WGS84 semi-major axis (m) and first eccentricity squared.
WGS84_A, WGS84_E2 = 6_378_137.0, 6.694379990141317e-3


@dataclass(frozen=True)
class Area:
    """What a file gives the core: the area's size, its obstacles (config dicts) and the
    shift from the file's coordinates to the area's (area = file − origin)."""

    width: float
    height: float
    obstacles: tuple[dict[str, Any], ...]
    origin: tuple[float, float]
    #: A lon/lat outline's tangent point (degrees): ``enu`` about it, less ``origin`` (after
    #: dividing by the scale), gives the area's coordinates.
    lonlat_centre: tuple[float, float] | None = None


def enu(lon: np.ndarray, lat: np.ndarray, lon0: float, lat0: float) -> tuple[np.ndarray, ...]:
    """WGS84 longitude and latitude (degrees) to east and north metres on the plane tangent
    to the ellipsoid at (lon0, lat0): through earth-centred coordinates, exactly."""

    def ecef(lo: np.ndarray, la: np.ndarray) -> np.ndarray:
        lo, la = np.radians(lo), np.radians(la)
        n = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(la) ** 2)
        return np.stack(
            [
                n * np.cos(la) * np.cos(lo),
                n * np.cos(la) * np.sin(lo),
                n * (1 - WGS84_E2) * np.sin(la),
            ]
        )

    origin = ecef(np.array(lon0), np.array(lat0))[:, None]
    d = ecef(np.asarray(lon, float), np.asarray(lat, float)) - origin
    lo, la = math.radians(lon0), math.radians(lat0)
    east = -math.sin(lo) * d[0] + math.cos(lo) * d[1]
    north = (
        -math.sin(la) * math.cos(lo) * d[0]
        - math.sin(la) * math.sin(lo) * d[1]
        + math.cos(la) * d[2]
    )
    return east, north


def _geometry(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(read_text(path, "area shape"))
    except json.JSONDecodeError as err:
        raise FileFormatError(
            f"area shape {path}: is not JSON ({err.msg}, line {err.lineno})"
        ) from None
    if isinstance(data, dict) and data.get("type") == "FeatureCollection":
        features = data.get("features") or []
        if len(features) != 1:
            raise FileFormatError(
                f"area shape {path}: a FeatureCollection must hold exactly one Feature, "
                f"got {len(features)}"
            )
        data = features[0]
    if isinstance(data, dict) and data.get("type") == "Feature":
        data = data.get("geometry")
    kind = data.get("type") if isinstance(data, dict) else type(data).__name__
    if kind not in ("Polygon", "MultiPolygon"):
        raise FileFormatError(f"area shape {path}: is a {kind}, not a Polygon or MultiPolygon")
    return data


def load_shape(path: str | Path, crs: str = "metres", scale: float = 1.0) -> Area:
    """The area of a GeoJSON ``Polygon`` or ``MultiPolygon`` (a bare geometry, a Feature,
    or a FeatureCollection of one Feature), in metres, or in WGS84 longitude and latitude
    with ``crs = "lonlat"`` (projected onto the plane tangent at the bounding box's centre),
    divided by ``scale`` (metres per area unit).
    """
    import shapely
    from shapely.geometry import box, shape
    from shapely.validation import explain_validity

    path = Path(path)
    geometry = _geometry(path)
    try:
        polygon = shape(geometry)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as err:
        raise FileFormatError(f"area shape {path}: malformed coordinates ({err})") from None
    centre = None
    if crs == "lonlat":
        x0, y0, x1, y1 = polygon.bounds
        lon0, lat0 = (x0 + x1) / 2, (y0 + y1) / 2
        centre = (lon0, lat0)
        polygon = shapely.transform(
            polygon, lambda xy: np.column_stack(enu(xy[:, 0], xy[:, 1], lon0, lat0))
        )
    if not polygon.is_valid:
        raise FileFormatError(f"area shape {path}: invalid polygon: {explain_validity(polygon)}")
    if polygon.area <= 0:
        raise FileFormatError(f"area shape {path}: invalid polygon: it encloses no area")
    x0, y0, x1, y1 = polygon.bounds
    polygon = shapely.transform(polygon, lambda xy: (xy - [x0, y0]) / scale)
    width, height = (x1 - x0) / scale, (y1 - y0) / scale
    # Outside the outline and inside its holes: the box less the polygon, cut into pieces
    # without holes (a polygon obstacle is one ring).
    pieces = _without_holes(box(0, 0, width, height).difference(polygon))
    obstacles = tuple(
        {"kind": "polygon", "points": [[x, y] for x, y in list(p.exterior.coords)[:-1]]}
        for p in pieces
        if p.area > 1e-9
    )
    return Area(width, height, obstacles, (x0 / scale, y0 / scale), centre)


def _without_holes(region: Any) -> list[Any]:
    """The polygons of ``region``, each cut along a vertical line through a hole until none
    has one."""
    from shapely.geometry import LineString
    from shapely.ops import split

    todo = list(getattr(region, "geoms", [region]))
    done = []
    while todo:
        p = todo.pop()
        if p.geom_type != "Polygon" or p.is_empty:
            todo.extend(getattr(p, "geoms", []))
            continue
        if not p.interiors:
            done.append(p)
            continue
        x = p.interiors[0].centroid.x
        _, y0, _, y1 = p.bounds
        todo.extend(split(p, LineString([(x, y0 - 1), (x, y1 + 1)])).geoms)
    return done


def merge_rectangles(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Rectangles (column, row, columns, rows) that cover exactly the True cells of a 2-D
    array, none overlapping: runs of each row, stacked with the identical runs of the rows
    below them."""
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (start, end) -> first row
    rows = blocked.shape[0]
    for r in range(rows + 1):
        runs: set[tuple[int, int]] = set()
        if r < rows:
            row = np.concatenate([[False], blocked[r], [False]]).astype(np.int8)
            edges = np.flatnonzero(np.diff(row))
            runs = set(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
        for run in [run for run in open_runs if run not in runs]:
            first = open_runs.pop(run)
            rects.append((run[0], first, run[1] - run[0], r - first))
        for run in runs:
            open_runs.setdefault(run, r)
    return rects


def _occupancy_values(yaml_path: Path, meta: dict[str, Any]) -> np.ndarray:
    """Blocked cells (occupied or unknown) of the map's image, row 0 at the top, read as
    ``map_server`` documents its value interpretation."""
    from PIL import Image, UnidentifiedImageError

    image_path = (yaml_path.parent / str(meta["image"])).resolve()
    try:
        with Image.open(image_path) as img:
            img.load()
            bands = img.getbands()
            has_alpha = "A" in bands
            rgba = np.asarray(img.convert("RGBA" if has_alpha else "RGB"), dtype=np.float64)
    except FileNotFoundError:
        raise FileFormatError(
            f"occupancy map {yaml_path}: its image {image_path} does not exist"
        ) from None
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise FileFormatError(
            f"occupancy map {yaml_path}: cannot read its image {image_path} ({err})"
        ) from None
    colour = rgba[..., :3].mean(axis=2)
    mode = str(meta.get("mode", "trinary"))
    if mode == "raw":
        return colour != 0
    p = colour / 255.0 if int(meta.get("negate", 0)) else (255.0 - colour) / 255.0
    free = p < float(meta.get("free_thresh", 0.196))
    if mode == "scale" and has_alpha:
        free &= rgba[..., 3] == 255.0
    return ~free


def _yaml_problem(err: Exception) -> str:
    """PyYAML's complaint in one line: what, and where (line and column, from 1), without
    the quoted source and caret it prints below."""
    problem = getattr(err, "problem", None) or getattr(err, "context", None) or "unreadable"
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return " ".join(f"{problem}{where}".split())


def load_occupancy(path: str | Path, scale: float = 1.0) -> Area:
    """The area of a ROS ``map_server`` map (YAML, with its PGM or PNG image): the map's
    extent, its occupied and unknown cells as boxes (neither entered nor covered), in units
    of ``scale`` metres."""
    import yaml

    path = Path(path)
    try:
        meta = yaml.safe_load(read_text(path, "occupancy map"))
    except yaml.YAMLError as err:
        raise FileFormatError(f"occupancy map {path}: is not YAML: {_yaml_problem(err)}") from None
    if not isinstance(meta, dict):
        raise FileFormatError(f"occupancy map {path}: is not a YAML mapping")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise FileFormatError(f"occupancy map {path}: has no {key!r}")
    try:
        res = float(meta["resolution"])
        ox, oy, yaw = (float(v) for v in meta["origin"])
        occupied, free = (
            float(meta.get("occupied_thresh", 0.65)),
            float(meta.get("free_thresh", 0.196)),
        )
    except (TypeError, ValueError):
        raise FileFormatError(
            f"occupancy map {path}: resolution, origin and thresholds must be numbers"
        ) from None
    if not (math.isfinite(res) and res > 0):
        raise FileFormatError(
            f"occupancy map {path}: resolution must be a positive number, got {res}"
        )
    if yaw != 0.0:
        raise FileFormatError(
            f"occupancy map {path}: origin yaw must be 0 (a rotated map), got {yaw}"
        )
    if not 0 <= free <= occupied <= 1:
        raise FileFormatError(
            f"occupancy map {path}: need 0 <= free_thresh <= occupied_thresh <= 1"
        )
    if str(meta.get("mode", "trinary")) not in ("trinary", "scale", "raw"):
        raise FileFormatError(f"occupancy map {path}: mode must be trinary, scale or raw")
    blocked = _occupancy_values(path, meta)
    res /= scale  # area units per pixel
    rows, cols = blocked.shape
    # Row 0 of the image is the top of the map: flip so that row 0 is y = 0.
    rects = merge_rectangles(blocked[::-1])
    obstacles = tuple(
        {
            "kind": "box",
            "center": [(c + w / 2) * res, (r + h / 2) * res],
            "size": [w * res, h * res],
        }
        for c, r, w, h in rects
    )
    return Area(cols * res, rows * res, obstacles, (ox / scale, oy / scale))
