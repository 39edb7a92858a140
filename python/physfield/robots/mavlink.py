"""MAVLink 2 UAVs (the ``mavlink`` extra, pymavlink): PX4 in offboard mode and ArduPilot in
guided mode, flown by velocity setpoints from a companion computer (docs/robots.md).

- ``MavlinkTeam`` is a ``Team``: each vehicle's ``LOCAL_POSITION_NED`` (x north, y east)
  comes into the area's frame (x east, y north) from its own origin; on a lon/lat area its
  ``GLOBAL_POSITION_INT`` is projected with the area's own tangent plane instead. Commands
  go out as ``SET_POSITION_TARGET_LOCAL_NED``, velocity only (every other field masked),
  in ``MAV_FRAME_LOCAL_NED`` with no vertical speed (the vehicle holds its altitude), at
  the control rate; a 1 Hz heartbeat says an onboard controller is there.
- It never arms and never switches modes unless asked (``arm``): the pilot does both.
- On closing (Ctrl-C, a lost link, an error, the end) it streams zero-velocity setpoints
  for a second, then stops, so the autopilot's own offboard-loss failsafe takes over.
- ``play_vehicles`` is the stand-in: an episode's bodies as MAVLink vehicles with PX4
  heartbeats and ``LOCAL_POSITION_NED`` at 30 Hz, hovering after a second without setpoints.

One connection per robot (``udpin:127.0.0.1:14540`` gives robot i port 14540 + i; its
system id is free), or one shared by all (``shared``), told apart by system ids 1…N.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from physfield.config import Config
from physfield.errors import ArgumentError
from physfield.robots.team import Mailbox

__all__ = [
    "FRAME_LOCAL_NED",
    "VELOCITY_ONLY",
    "MavlinkOptions",
    "MavlinkTeam",
    "play_vehicles",
    "robot_urls",
]

#: ``SET_POSITION_TARGET_LOCAL_NED.type_mask``: ignore position (1, 2, 4), acceleration
#: (64, 128, 256), yaw (1024) and yaw rate (2048); use the velocity.
VELOCITY_ONLY = 1 | 2 | 4 | 64 | 128 | 256 | 1024 | 2048
FRAME_LOCAL_NED = 1
#: MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID: a companion computer's heartbeat.
ONBOARD_CONTROLLER, AUTOPILOT_INVALID = 18, 8
#: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4: the stand-in vehicles' heartbeat.
QUADROTOR, AUTOPILOT_PX4, AUTOPILOT_ARDUPILOT = 2, 12, 3
#: Seconds of zero setpoints on closing, and the stand-in's offboard-loss timeout.
ZERO_FOR = 1.0
OFFBOARD_LOSS = 1.0
_URL = re.compile(r"^(udpin|udpout|udp|tcp|tcpin):([A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(\d{1,5})$")


def _mavutil() -> Any:
    # MAVLink 2 framing, chosen before pymavlink is first imported.
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    return mavutil


@dataclass(frozen=True)
class MavlinkOptions:
    """How ``fly`` and ``robots`` reach MAVLink vehicles: a pymavlink connection string,
    one connection per robot or ``shared``; each robot's local NED origin in the area's
    frame (one for all, or one per robot; none: the area's corner); ``arm`` to arm and
    switch to offboard (PX4) or guided (ArduPilot) mode."""

    url: str
    shared: bool = False
    arm: bool = False
    origins: tuple[tuple[float, float], ...] = ()
    stale_after: float = 0.5
    match_timeout: float = 10.0

    def origin(self, robot: int) -> tuple[float, float]:
        if not self.origins:
            return (0.0, 0.0)
        return self.origins[robot] if len(self.origins) > 1 else self.origins[0]


def robot_urls(url: str, robots: int, shared: bool) -> list[str]:
    """The connection strings: ``url`` once (shared, or a serial port), or one per robot
    with the port counted up; a one-line ``ArgumentError`` for what pymavlink cannot use."""
    m = _URL.match(url)
    if m is None:
        if url.startswith("/dev/") or url.upper().startswith("COM"):
            if not shared and robots > 1:
                raise ArgumentError("mavlink", repr(url), "a serial port needs --mavlink-shared")
            return [url]
        raise ArgumentError(
            "mavlink",
            repr(url),
            "must be udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial port",
        )
    kind, host, port = m.group(1), m.group(2), int(m.group(3))
    last = port if shared else port + robots - 1
    if not port > 0 or last > 65535:
        raise ArgumentError("mavlink", repr(url), f"ports {port}–{last} must lie in 1–65535")
    if shared:
        return [url]
    return [f"{kind}:{host}:{port + i}" for i in range(robots)]


def _lonlat_projection(cfg: Config) -> Callable[[float, float], tuple[float, float]] | None:
    """(lon, lat) degrees → the area's (x, y), for an area read from a lon/lat outline."""
    if cfg.area.crs != "lonlat" or not cfg.area.shape:
        return None
    from physfield import areas

    area = areas.load_shape(cfg.area.shape, "lonlat", cfg.area.scale)
    lon0, lat0 = area.lonlat_centre  # type: ignore[misc]
    scale, (ox, oy) = cfg.area.scale, area.origin

    def project(lon: float, lat: float) -> tuple[float, float]:
        east, north = areas.enu(np.array([lon]), np.array([lat]), lon0, lat0)
        return float(east[0]) / scale - ox, float(north[0]) / scale - oy

    return project


class _Link:
    """One pymavlink connection, its writes serialised (readers and writers share it)."""

    def __init__(self, url: str, system: int, component: int) -> None:
        mavutil = _mavutil()
        try:
            self.conn = mavutil.mavlink_connection(
                url, source_system=system, source_component=component, autoreconnect=True
            )
        except OSError as err:
            raise ConnectionError(f"cannot open MAVLink connection {url}: {err}") from None
        kind, _, rest = url.partition(":")
        host = rest.rpartition(":")[0]
        if kind == "udpout" and host in ("127.0.0.1", "localhost"):
            # pymavlink leaves an outgoing socket on every interface: keep a loopback
            # peer's replies on loopback.
            self.conn.port.bind(("127.0.0.1", 0))
        self.url = url
        self.lock = threading.Lock()

    def send(self, message: str, *fields: Any, system: int | None = None) -> None:
        """``mav.<message>_send(*fields)``, from ``system`` when given (the stand-in sends
        for many vehicles); dropped when nothing is there (udpin before a first packet)."""
        with self.lock:
            if system is not None:
                self.conn.mav.srcSystem = system
            with contextlib.suppress(OSError):
                getattr(self.conn.mav, f"{message}_send")(*fields)

    def close(self) -> None:
        self.conn.close()


class MavlinkTeam:
    """``robots`` MAVLink vehicles as a ``Team`` (real time only)."""

    def __init__(self, options: MavlinkOptions, cfg: Config) -> None:
        self.options, n = options, cfg.agents.count
        self._poses = Mailbox(n, "position", None, notify=False)
        self._urls = robot_urls(options.url, n, options.shared)
        self._project = _lonlat_projection(cfg)
        # Our own system id: a GCS-like 255 would draw PX4's GCS failsafes; a companion
        # computer shares the vehicle's id in practice, but one process flies many.
        self._links = [_Link(url, 245, 191) for url in self._urls]
        self._systems: list[int | None] = [None] * n
        self._autopilots: list[int | None] = [None] * n
        self._heard = -math.inf
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._read, args=(k,), daemon=True)
            for k in range(len(self._links))
        ]
        self._threads.append(threading.Thread(target=self._heartbeats, daemon=True))
        self._started = time.monotonic()
        self._last_commands = np.zeros((n, 2))
        for t in self._threads:
            t.start()

    # --- Team -------------------------------------------------------------------------
    @property
    def robots(self) -> int:
        return len(self._systems)

    @property
    def lockstep(self) -> bool:
        return False  # MAVLink vehicles fly in real time

    @property
    def poses(self) -> Mailbox:
        return self._poses

    @property
    def lost(self) -> str:
        return f"lost the MAVLink vehicles (none heard for {self._silence():g} s)"

    def _silence(self) -> float:
        return max(2.0, 4 * self.options.stale_after)

    def channels(self, robot: int) -> tuple[str, str]:
        url = self._urls[0 if self.options.shared else robot]
        system = f" system {robot + 1}" if self.options.shared else ""
        return f"{url}{system} LOCAL_POSITION_NED", f"{url}{system} SET_POSITION_TARGET_LOCAL_NED"

    def send(self, commands: np.ndarray) -> None:
        self._last_commands = np.asarray(commands, dtype=float).copy()
        boot_ms = int((time.monotonic() - self._started) * 1000) & 0xFFFFFFFF
        for robot, (vx, vy) in enumerate(self._last_commands):
            system = self._systems[robot]
            if system is None:
                continue
            link = self._links[0 if self.options.shared else robot]
            # Area (east, north) → NED (north, east); no vertical speed: hold altitude.
            north, east = float(vy), float(vx)
            link.send(
                "set_position_target_local_ned",
                *(boot_ms, system, 1, FRAME_LOCAL_NED, VELOCITY_ONLY, 0, 0, 0),
                *(north, east, 0, 0, 0, 0, 0, 0),
            )

    def unmatched(self, timeout: float) -> list[int]:
        deadline = time.monotonic() + timeout
        while None in self._systems and time.monotonic() < deadline:
            time.sleep(0.01)
        if self.options.arm:
            self._arm()
        return [i for i, s in enumerate(self._systems) if s is None]

    def connected(self) -> bool:
        # UDP has no connection to lose: a link is lost when no vehicle has been heard for
        # four stale intervals (at least two seconds: a heartbeat's period and then some).
        return time.monotonic() - self._heard < self._silence()

    def close(self) -> None:
        """Zero setpoints for a second, then silence (the autopilot's failsafe takes over)."""
        zero = np.zeros_like(self._last_commands)
        end = time.monotonic() + ZERO_FOR
        while time.monotonic() < end:
            self.send(zero)
            time.sleep(0.1)
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        for link in self._links:
            link.close()

    # --- inside -----------------------------------------------------------------------
    def _robot(self, link: int, system: int) -> int | None:
        if not self.options.shared:
            return link
        return system - 1 if 1 <= system <= self.robots else None

    def _read(self, k: int) -> None:
        link = self._links[k]
        wanted = ["HEARTBEAT", "GLOBAL_POSITION_INT" if self._project else "LOCAL_POSITION_NED"]
        while not self._stop.is_set():
            try:
                msg = link.conn.recv_match(type=wanted, blocking=True, timeout=0.05)
            except (OSError, ValueError):
                continue
            if msg is None:
                continue
            robot = self._robot(k, msg.get_srcSystem())
            if robot is None:
                continue
            now = time.monotonic()
            self._heard = now
            kind = msg.get_type()
            if kind == "HEARTBEAT":
                if msg.type != ONBOARD_CONTROLLER and msg.autopilot != AUTOPILOT_INVALID:
                    self._systems[robot] = msg.get_srcSystem()
                    self._autopilots[robot] = msg.autopilot
            elif kind == "LOCAL_POSITION_NED":
                ox, oy = self.options.origin(robot)
                stamp = int(msg.time_boot_ms) * 1_000_000
                self._poses.put(robot, ox + msg.y, oy + msg.x, stamp, now)
            else:  # GLOBAL_POSITION_INT, on a lon/lat area
                assert self._project is not None
                x, y = self._project(msg.lon / 1e7, msg.lat / 1e7)
                self._poses.put(robot, x, y, int(msg.time_boot_ms) * 1_000_000, now)

    def _heartbeats(self) -> None:
        while not self._stop.is_set():
            for link in self._links:
                link.send("heartbeat", ONBOARD_CONTROLLER, AUTOPILOT_INVALID, 0, 0, 4)
            self._stop.wait(1.0)

    def _arm(self) -> None:
        """Offboard (PX4: custom main mode 6) or guided (ArduPilot copter: mode 4), then
        arm; PX4 takes offboard only while setpoints stream, so a second of zeros first."""
        zero = np.zeros((self.robots, 2))
        for _ in range(10):
            self.send(zero)
            time.sleep(0.1)
        for robot, system in enumerate(self._systems):
            if system is None:
                continue
            link = self._links[0 if self.options.shared else robot]
            mode = (1, 6, 0) if self._autopilots[robot] == AUTOPILOT_PX4 else (1, 4, 0)
            # MAV_CMD_DO_SET_MODE (176), then MAV_CMD_COMPONENT_ARM_DISARM (400).
            link.send("command_long", system, 1, 176, 0, *mode, 0, 0, 0, 0)
            link.send("command_long", system, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)


def play_vehicles(
    cfg: Config,
    seed: int,
    options: MavlinkOptions,
    log: Callable[[str], None] = print,
    rate_hz: float = 30.0,
) -> np.ndarray:
    """Plays episode ``seed`` of ``cfg`` in real time as MAVLink vehicles (system ids 1…N):
    PX4 heartbeats at 1 Hz, ``LOCAL_POSITION_NED`` at ``rate_hz``, velocity setpoints
    obeyed (a vehicle hovers a second after its last); the trajectory flown, one row per
    control interval and the start."""
    from physfield.robots.standin import EpisodeBodies, paced

    n = cfg.agents.count
    dt = cfg.episode.physics_dt
    per_control = max(1, round(cfg.episode.control_interval / dt))
    per_sample = max(1, round(1.0 / (rate_hz * dt)))
    steps = round(cfg.episode.duration / dt)
    urls = robot_urls(options.url, n, options.shared)
    links = [_Link(url, 1, 1) for url in urls]
    commands = Mailbox(n, "setpoint")
    stop = threading.Event()

    def link_of(robot: int) -> _Link:
        return links[0 if options.shared else robot]

    def read(k: int) -> None:
        while not stop.is_set():
            try:
                msg = links[k].conn.recv_match(
                    type="SET_POSITION_TARGET_LOCAL_NED", blocking=True, timeout=0.05
                )
            except (OSError, ValueError):
                continue
            if msg is None or msg.coordinate_frame != FRAME_LOCAL_NED:
                continue
            if msg.type_mask & (8 | 16):  # no horizontal velocity in it
                continue
            robot = msg.target_system - 1 if options.shared else k
            if 0 <= robot < n:
                commands.put(robot, float(msg.vy), float(msg.vx), 0, time.monotonic())

    bodies = EpisodeBodies(cfg, seed, log, "vehicle")
    working = bodies.working
    started = time.monotonic()

    def heartbeat() -> None:
        while not stop.is_set():
            for robot in np.nonzero(working)[0]:
                link_of(int(robot)).send(
                    "heartbeat", QUADROTOR, AUTOPILOT_PX4, 1, 6 << 16, 4, system=int(robot) + 1
                )
            stop.wait(1.0)

    def publish(positions: np.ndarray, velocities: np.ndarray) -> None:
        boot_ms = int((time.monotonic() - started) * 1000)
        for robot in np.nonzero(working)[0]:
            ox, oy = options.origin(int(robot))
            (x, y), (vx, vy) = positions[robot], velocities[robot]
            # Area (east, north) → NED (north, east), from the vehicle's own origin.
            ned = (float(y - oy), float(x - ox), 0.0, float(vy), float(vx), 0.0)
            link_of(int(robot)).send("local_position_ned", boot_ms, *ned, system=int(robot) + 1)

    threads = [threading.Thread(target=read, args=(k,), daemon=True) for k in range(len(links))]
    threads.append(threading.Thread(target=heartbeat, daemon=True))
    for t in threads:
        t.start()
    try:
        positions = bodies.starts
        previous = positions.copy()
        trajectory = [positions.copy()]
        # The episode's clock starts with the first setpoint: until then the vehicles hold
        # their starts, saying where they are (for at most the match timeout).
        deadline = time.monotonic() + options.match_timeout
        while not commands.count.any() and time.monotonic() < deadline:
            publish(positions, np.zeros((n, 2)))
            time.sleep(per_sample * dt)
        for step in paced(steps, dt):
            with commands.changed:
                now = time.monotonic()
                current = commands.xy.copy()
                current[now - commands.received > OFFBOARD_LOSS] = 0.0  # hover
            positions = bodies.step(current)
            done = step + 1
            if done % per_sample == 0:
                velocities = (positions - previous) / (per_sample * dt)
                previous = positions.copy()
                publish(positions, velocities)
            if done % per_control == 0:
                trajectory.append(np.where(working[:, None], positions, np.nan))
        return np.array(trajectory)
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=2.0)
        for link in links:
            link.close()
