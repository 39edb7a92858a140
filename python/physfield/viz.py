"""Foxglove (the ``viz`` extra): an episode as Foxglove messages, written into an MCAP file
(``physfield export --mcap``) or served live on a WebSocket bound to 127.0.0.1
(``simulate --live``, ``fly --live``), for Foxglove or its open fork Lichtblick.

Channels, all in the frame ``map`` (x east, y north, metres):

- ``/scene`` (``foxglove.SceneUpdate``): the area's border and obstacles (entity ``map``),
  the agents as spheres (``agents``), each agent's path so far (``trajectories``);
- ``/agents`` (``foxglove.PosesInFrame``): every working agent's position, each sample;
- ``/field`` (``foxglove.Grid``): the interior generators' weights, at every field update;
- ``/coverage`` (``foxglove.Grid``): visits per coverage cell, at the end;
- ``/failures`` (``foxglove.Log``): one message per agent failure;
- ``/metrics`` (JSON): time, covered m² and fraction, working agents, each sample.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from physfield.config import Config
from physfield.episode import Episode, new_file_mode

__all__ = ["CHANNELS", "LiveServer", "export_mcap", "replay"]

FRAME = "map"
CHANNELS = ("/scene", "/agents", "/field", "/coverage", "/failures", "/metrics")
METRICS_SCHEMA = {
    "type": "object",
    "properties": {
        "t": {"type": "number"},
        "coverage_m2": {"type": "number"},
        "coverage_fraction": {"type": "number"},
        "working": {"type": "integer"},
    },
}


def _ns(t: float) -> int:
    return round(t * 1e9)


class Channels:
    """The channels of one context (a file or a server), and how to log to them."""

    def __init__(self, cfg: Config, context: Any) -> None:
        import foxglove
        from foxglove import channels as ch

        self.cfg = cfg
        self.scene = ch.SceneUpdateChannel("/scene", context=context)
        self.agents = ch.PosesInFrameChannel("/agents", context=context)
        self.field = ch.GridChannel("/field", context=context)
        self.coverage = ch.GridChannel("/coverage", context=context)
        self.failures = ch.LogChannel("/failures", context=context)
        schema = foxglove.Schema(
            name="physfield.Metrics",
            encoding="jsonschema",
            data=json.dumps(METRICS_SCHEMA).encode(),
        )
        self.metrics = foxglove.Channel(
            "/metrics", schema=schema, message_encoding="json", context=context
        )

    def _m(self) -> Any:
        from foxglove import messages

        return messages

    def _pose(self, x: float, y: float, z: float = 0.0) -> Any:
        m = self._m()
        return m.Pose(position=m.Vector3(x=x, y=y, z=z), orientation=m.Quaternion(w=1.0))

    def map(self, t: float, obstacles: tuple[Any, ...]) -> None:
        """The border and the obstacles (boxes, discs, polygon outlines)."""
        m = self._m()
        w, h = self.cfg.area.width, self.cfg.area.height
        grey = m.Color(r=0.4, g=0.4, b=0.4, a=1.0)

        def ring(points: list[tuple[float, float]]) -> Any:
            pts = [m.Point3(x=x, y=y, z=0.0) for x, y in [*points, points[0]]]
            return m.LinePrimitive(
                type=m.LinePrimitiveLineType.LineStrip, thickness=0.1, points=pts, color=grey
            )

        cubes, cylinders, lines = [], [], [ring([(0, 0), (w, 0), (w, h), (0, h)])]
        for o in obstacles:
            if o.kind == "box":
                cubes.append(
                    m.CubePrimitive(
                        pose=self._pose(o.center[0], o.center[1], 0.5),
                        size=m.Vector3(x=o.size[0], y=o.size[1], z=1.0),
                        color=grey,
                    )
                )
            elif o.kind == "circle":
                d = 2 * o.radius
                cylinders.append(
                    m.CylinderPrimitive(
                        pose=self._pose(o.center[0], o.center[1], 0.5),
                        size=m.Vector3(x=d, y=d, z=1.0),
                        bottom_scale=1.0,
                        top_scale=1.0,
                        color=grey,
                    )
                )
            else:
                lines.append(ring([tuple(p) for p in o.points]))
        entity = m.SceneEntity(
            timestamp=m.Timestamp.from_epoch_secs(t)
            if hasattr(m.Timestamp, "from_epoch_secs")
            else None,
            frame_id=FRAME,
            id="map",
            cubes=cubes,
            cylinders=cylinders,
            lines=lines,
        )
        self.scene.log(m.SceneUpdate(entities=[entity]), log_time=_ns(t))

    def sample(
        self, t: float, positions: np.ndarray, coverage: tuple[float, float] | None = None
    ) -> None:
        """The agents at time ``t`` (NaN rows: failed), and the metrics."""
        m = self._m()
        working = np.isfinite(positions).all(axis=1)
        poses = [self._pose(float(x), float(y)) for x, y in positions[working]]
        self.agents.log(m.PosesInFrame(frame_id=FRAME, poses=poses), log_time=_ns(t))
        d = 2 * self.cfg.agents.radius
        blue = m.Color(r=0.1, g=0.3, b=0.9, a=1.0)
        spheres = [
            m.SpherePrimitive(pose=p, size=m.Vector3(x=d, y=d, z=d), color=blue) for p in poses
        ]
        entity = m.SceneEntity(frame_id=FRAME, id="agents", spheres=spheres)
        self.scene.log(m.SceneUpdate(entities=[entity]), log_time=_ns(t))
        row = {"t": t, "working": int(working.sum())}
        if coverage is not None:
            row |= {"coverage_m2": coverage[0], "coverage_fraction": coverage[1]}
        self.metrics.log(row, log_time=_ns(t))

    def trajectories(self, t: float, trajectory: np.ndarray) -> None:
        """Each agent's path so far, (T, agents, 2), NaN where it had failed."""
        m = self._m()
        lines = []
        for i in range(trajectory.shape[1]):
            path = trajectory[:, i]
            path = path[np.isfinite(path).all(axis=1)]
            if len(path) >= 2:
                pts = [m.Point3(x=float(x), y=float(y), z=0.0) for x, y in path]
                color = m.Color(r=0.1, g=0.3, b=0.9, a=0.6)
                lines.append(
                    m.LinePrimitive(
                        type=m.LinePrimitiveLineType.LineStrip,
                        thickness=0.05,
                        points=pts,
                        color=color,
                    )
                )
        entity = m.SceneEntity(frame_id=FRAME, id="trajectories", lines=lines)
        self.scene.log(m.SceneUpdate(entities=[entity]), log_time=_ns(t))

    def grid(
        self, channel: Any, t: float, values: np.ndarray, origin: tuple[float, float], cell: float
    ) -> None:
        """``values`` (columns along x, rows along y) as float32 cells of ``cell`` metres."""
        m = self._m()
        cols = values.shape[0]
        data = np.ascontiguousarray(values.T, dtype=np.float32).tobytes()
        field = m.PackedElementField(
            name="value", offset=0, type=m.PackedElementFieldNumericType.Float32
        )
        channel.log(
            m.Grid(
                frame_id=FRAME,
                pose=self._pose(origin[0], origin[1]),
                column_count=cols,
                cell_size=m.Vector2(x=cell, y=cell),
                row_stride=4 * cols,
                cell_stride=4,
                fields=[field],
                data=data,
            ),
            log_time=_ns(t),
        )

    def failure(self, t: float, agent: int) -> None:
        m = self._m()
        message = f"agent {agent} failed at {t:.2f} s"
        self.failures.log(
            m.Log(level=m.LogLevel.Warning, message=message, name="physfield"), log_time=_ns(t)
        )


def lattice(
    generators: np.ndarray, weights: np.ndarray, spacing: float
) -> tuple[np.ndarray, tuple[float, float], float]:
    """Interior ``weights`` at ``generators`` on their lattice (NaN where none), its
    origin and cell."""
    g = generators
    x0, y0 = g[:, 0].min(), g[:, 1].min()
    ix = np.rint((g[:, 0] - x0) / spacing).astype(int)
    iy = np.rint((g[:, 1] - y0) / spacing).astype(int)
    values = np.full((ix.max() + 1, iy.max() + 1), np.nan)
    values[ix, iy] = weights
    return values, (x0 - spacing / 2, y0 - spacing / 2), spacing


def _weights_lattice(ep: Episode, row: int) -> tuple[np.ndarray, tuple[float, float], float]:
    """Interior weights of ``field_weights[row]`` on their lattice (NaN where none)."""
    return lattice(ep.generators, ep.field_weights[row], ep.config.field.generator_spacing)


def log_episode(
    channels: Channels, ep: Episode, before: Callable[[float], None] | None = None
) -> None:
    """Every message of ``ep``, in time order; ``before(t)`` runs before each sample's
    messages (a live replay waits there for its time to come)."""
    channels.map(0.0, ep.obstacles)
    updates = list(zip(ep.field_times, range(len(ep.field_times)), strict=True))
    failures = sorted((t, i) for i, t in enumerate(ep.failure_times) if math.isfinite(t))
    for k, t in enumerate(ep.times):
        if before is not None:
            before(float(t))
        while updates and updates[0][0] <= t:
            ft, row = updates.pop(0)
            values, origin, cell = _weights_lattice(ep, row)
            channels.grid(channels.field, float(ft), values, origin, cell)
            channels.trajectories(float(ft), ep.trajectory[: k + 1])
        while failures and failures[0][0] <= t:
            ft, agent = failures.pop(0)
            channels.failure(float(ft), agent)
        covered = float(ep.coverage_curve[k])
        fraction = covered / ep.coverable_m2 if ep.coverable_m2 else 0.0
        channels.sample(float(t), ep.trajectory[k], (covered, fraction))
    end = float(ep.times[-1])
    channels.trajectories(end, ep.trajectory)
    channels.grid(
        channels.coverage, end, ep.visits.astype(float), (0.0, 0.0), ep.config.coverage.cell
    )


def export_mcap(ep: Episode, path: Path) -> Path:
    """Writes ``ep`` as an MCAP file at ``path``, atomically (a failed export leaves what
    was there)."""
    import foxglove

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.fchmod(fd, new_file_mode())
    os.close(fd)
    try:
        context = foxglove.Context()
        writer = foxglove.open_mcap(tmp, allow_overwrite=True, context=context)
        try:
            log_episode(Channels(ep.config, context), ep)
        finally:
            writer.close()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class LiveServer:
    """A Foxglove WebSocket server on 127.0.0.1 (``port`` 0: any free one) with the
    channels above."""

    def __init__(self, cfg: Config, port: int = 8765, host: str = "127.0.0.1") -> None:
        import foxglove

        self.cfg = cfg
        self.context = foxglove.Context()
        self.channels = Channels(cfg, self.context)
        self.server = foxglove.start_server(host=host, port=port, context=self.context)
        self.port = int(self.server.port)
        self._map_at = -math.inf
        self._obstacles = cfg.area.obstacles

    def sample(self, t: float, positions: np.ndarray) -> None:
        """The agents at ``t``; the map again every second, for viewers that join late."""
        now = time.monotonic()
        if now - self._map_at >= 1.0:
            self.channels.map(t, self._obstacles)
            self._map_at = now
        self.channels.sample(t, positions)

    def grids(
        self,
        t: float,
        generators: np.ndarray,
        weights: np.ndarray | None,
        visits: np.ndarray,
        covered: tuple[float, float],
    ) -> None:
        """The field's weights now (``None``: no field), the coverage grid's visits and the
        covered area (m², fraction), as ``simulate --live`` shows them."""
        if weights is not None:
            values, origin, cell = lattice(generators, weights, self.cfg.field.generator_spacing)
            self.channels.grid(self.channels.field, t, values, origin, cell)
        self.channels.grid(
            self.channels.coverage, t, visits.astype(float), (0.0, 0.0), self.cfg.coverage.cell
        )
        self.channels.metrics.log(
            {"t": t, "coverage_m2": covered[0], "coverage_fraction": covered[1]}, log_time=_ns(t)
        )

    def set_map(self, obstacles: tuple[Any, ...]) -> None:
        """The obstacles the map entity shows (an episode's, random ones included)."""
        self._obstacles = obstacles
        self._map_at = -math.inf

    def stop(self) -> None:
        self.server.stop()


def replay(ep: Episode, server: LiveServer, speed: float = 1.0, loops: int | None = None) -> None:
    """Plays ``ep`` on ``server`` at ``speed`` × real time, every channel, over and over
    (``loops`` times, or until interrupted)."""
    done = 0
    while loops is None or done < loops:
        start = time.monotonic()

        def wait(t: float, start: float = start) -> None:
            delay = start + t / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)

        log_episode(server.channels, ep, before=wait)
        done += 1
