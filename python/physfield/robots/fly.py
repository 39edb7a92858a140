"""``physfield fly``: a PhysField controller flying ROS 2 robots over Zenoh (docs/robots.md).

Per robot it subscribes to a ``geometry_msgs/msg/PoseStamped`` topic and publishes a
``geometry_msgs/msg/Twist`` topic, in rmw_zenoh's wire format (``ros``, ``link``). The
controller is the one ``simulate`` runs, fed the measured poses (``_core.Pilot``).

Safety: a robot whose pose is older than ``stale_after`` gets a zero command and is
reported; one unheard for ``fail_after`` is failed for the controller (its teammates
replan around it as around any failure); commands are clipped to ``agents.max_speed``;
Ctrl-C, a lost router or peer, and any error send zero commands to every robot before the
call returns or raises.

In lockstep (``lockstep=True``) the robots' poses carry simulated time, one per physics
step, and each step waits for every working robot's pose before it goes on: a robot
silent for ``stale_after`` seconds of wall time is failed. Against ``physfield robots`` in
lockstep this reproduces ``simulate`` bit for bit.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from physfield import _core
from physfield.config import Config
from physfield.episode import Episode, parse_obstacles
from physfield.robots import ros
from physfield.robots.link import Link, Publisher, wait_matched

__all__ = ["FlyResult", "LinkLost", "fly"]


# Seconds the first commands wait for every robot's command subscription to be matched.
MATCH_TIMEOUT = 2.0


class LinkLost(ConnectionError):
    """The Zenoh session lost its router or peer."""


@dataclass
class FlyResult:
    """What was flown, and how the loop kept up."""

    episode: Episode
    # Pose received to command sent, ms, for every control step (real time).
    latencies_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # (seconds into the flight, robot) each time a robot's pose went stale.
    stale: list[tuple[float, int]] = field(default_factory=list)
    # Real time: control steps that fell due while the loop was late, taken together with
    # the next one (their commands never sent).
    missed_steps: int = 0


class Poses:
    """Every robot's latest pose (``xy``, ``stamp`` ns, ``received`` at, −∞ for none), and
    in lockstep each pose by the physics steps done at its stamp."""

    def __init__(self, robots: int, physics_dt: float, lockstep: bool) -> None:
        self.changed = threading.Condition()
        self.xy = np.zeros((robots, 2))
        self.stamp = np.zeros(robots, dtype=np.int64)
        self.received = np.full(robots, -math.inf)
        self.by_step: list[dict[int, tuple[float, float]]] = [{} for _ in range(robots)]
        self.dt, self.lockstep = physics_dt, lockstep

    def receiver(self, robot: int) -> Callable[[tuple[float, float, int], float], None]:
        def receive(pose: tuple[float, float, int], received: float) -> None:
            x, y, stamp = pose
            if not (math.isfinite(x) and math.isfinite(y)):
                print(f"physfield: robot {robot}: pose not finite; sample dropped", file=sys.stderr)
                return
            with self.changed:
                self.xy[robot] = x, y
                self.stamp[robot], self.received[robot] = stamp, received
                if self.lockstep:
                    self.by_step[robot][round(stamp / 1e9 / self.dt)] = (x, y)
                    # Only lockstep waits on the condition: in real time the loop polls,
                    # so hundreds of robots do not wake it hundreds of times a step.
                    self.changed.notify_all()

        return receive

    def wait_for(self, ready: Callable[[], bool], timeout: float) -> bool:
        with self.changed:
            return self.changed.wait_for(ready, timeout)

    def poll(self, ready: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not ready():
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.0002)
        return True


@dataclass
class _Flight:
    """What both loops fly with."""

    cfg: Config
    pilot: Any
    poses: Poses
    publishers: list[Publisher]
    link: Link
    per_control: int
    stale_after: float
    fail_after: float
    on_sample: Callable[[float, np.ndarray], None] | None
    log: Callable[[str], None]


def _send(publishers: list[Publisher], commands: np.ndarray) -> None:
    for pub, (vx, vy) in zip(publishers, commands, strict=True):
        pub.put(ros.encode_twist(vx, vy))


def fly(
    cfg: Config,
    genome: np.ndarray | None,
    seed: int,
    link: Link,
    pose_topics: list[str],
    cmd_topics: list[str],
    stale_after: float = 0.5,
    fail_after: float = 5.0,
    lockstep: bool = False,
    first_pose_timeout: float = 10.0,
    on_sample: Callable[[float, np.ndarray], None] | None = None,
    log: Callable[[str], None] = lambda line: print(line, file=sys.stderr, flush=True),
    on_map: Callable[[tuple[Any, ...]], None] | None = None,
) -> FlyResult:
    """Flies one episode of ``cfg`` (its duration) on the robots behind ``link``.
    ``on_map(obstacles)`` is called once with the episode's map, ``on_sample(t,
    positions)`` every control step (the live view). Raises ``LinkLost`` or
    ``TimeoutError`` after sending zero commands."""
    n = cfg.agents.count
    dt, period = cfg.episode.physics_dt, cfg.episode.control_interval
    per_control = max(1, round(period / dt))
    poses = Poses(n, dt, lockstep)
    for i, topic in enumerate(pose_topics):
        link.subscribe(topic, ros.POSE, ros.decode_pose, poses.receiver(i))
    publishers = [link.publisher(topic, ros.TWIST) for topic in cmd_topics]
    zero = np.zeros((n, 2))
    started = time.monotonic()
    try:

        def first() -> bool:
            if lockstep:
                return all(0 in s for s in poses.by_step)
            return bool(np.isfinite(poses.received).all())

        if not poses.poll(first, first_pose_timeout):
            silent = [pose_topics[i] for i in np.nonzero(~np.isfinite(poses.received))[0]]
            raise TimeoutError(f"no pose in {first_pose_timeout:g} s from {', '.join(silent)}")
        with poses.changed:
            starts = np.array([s[0] for s in poses.by_step]) if lockstep else poses.xy.copy()
        pilot = _core.Pilot(cfg.core(), genome, seed, starts)
        if on_map is not None:
            on_map(parse_obstacles(pilot.obstacles()))
        # A command sent before a robot's subscription is matched is lost (a lockstep team
        # would wait for it): give them a moment, not forever.
        wait_matched(publishers, MATCH_TIMEOUT)
        run = _lockstep if lockstep else _realtime
        flight = _Flight(
            cfg,
            pilot,
            poses,
            publishers,
            link,
            per_control,
            stale_after,
            fail_after,
            on_sample,
            log,
        )
        result = run(flight)
    except BaseException:
        _send(publishers, zero)
        log(f"physfield fly: sent zero commands to {n} robots")
        raise
    _send(publishers, zero)
    wall = time.monotonic() - started
    record = pilot.finish()
    episode = Episode.from_core(record, cfg, genome, seed, wall)
    return FlyResult(episode, *result)


def _lockstep(f: _Flight) -> tuple[np.ndarray, list[tuple[float, int]], int]:
    cfg, pilot, poses, publishers, link = f.cfg, f.pilot, f.poses, f.publishers, f.link
    per_control, stale_after, log = f.per_control, f.stale_after, f.log
    n = cfg.agents.count
    failed = np.zeros(n, dtype=bool)
    last = pilot.positions()
    stale: list[tuple[float, int]] = []
    step = 0
    while not pilot.finished:
        commands = pilot.decide()
        if step % per_control == 0:
            _send(publishers, np.where(failed[:, None], 0.0, commands))
            if f.on_sample is not None:
                f.on_sample(step * cfg.episode.physics_dt, last)
        done = step + 1

        def arrived(done: int = done) -> bool:
            return all(failed[i] or done in poses.by_step[i] for i in range(n))

        if not poses.wait_for(arrived, stale_after):
            if not link.connected():
                raise LinkLost("lost the Zenoh router or peer")
            for i in range(n):
                if not failed[i] and done not in poses.by_step[i]:
                    failed[i] = True
                    stale.append((done * cfg.episode.physics_dt, i))
                    log(
                        f"physfield fly: robot {i} silent for {stale_after:g} s: "
                        "failed, zero commands"
                    )
        with poses.changed:
            for i in range(n):
                if not failed[i]:
                    last[i] = poses.by_step[i].pop(done)
                    poses.by_step[i].pop(done - 1, None)
        pilot.sense(last, failed)
        step = done
    return np.zeros(0), stale, 0


def _realtime(f: _Flight) -> tuple[np.ndarray, list[tuple[float, int]], int]:
    cfg, pilot, poses, publishers, link = f.cfg, f.pilot, f.poses, f.publishers, f.link
    per_control, stale_after, fail_after, log = f.per_control, f.stale_after, f.fail_after, f.log
    n = cfg.agents.count
    period = cfg.episode.control_interval
    failed = np.zeros(n, dtype=bool)
    was_stale = np.zeros(n, dtype=bool)
    stale: list[tuple[float, int]] = []
    latencies: list[float] = []
    missed = taken = 0
    lost_since: float | None = None
    started = time.monotonic()
    commands = pilot.decide()
    _send(publishers, commands)
    while not pilot.finished:
        # Control step k is due k control intervals after the start. The loop wakes half an
        # interval before, and takes it as soon as every robot not stale has sent a pose
        # since (at most half an interval after it is due): it falls into step with the
        # robots' publishing, so a pose waits for the loop only as long as the loop takes,
        # and the controller's clock keeps the wall clock's.
        due_at = started + (taken + 1) * period
        delay = due_at - period / 2 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        skip = failed | was_stale

        def fresh(since: float = time.monotonic(), skip: np.ndarray = skip) -> bool:
            return bool(np.all(skip | (poses.received > since)))

        poses.poll(fresh, max(0.0, due_at + period / 2 - time.monotonic()))
        now = time.monotonic()
        # A step whose whole slot passed while the loop was late is missed: it is flown now,
        # with the next one, and counted.
        due = max(taken + 1, int((now - started) / period))
        missed += due - taken - 1
        steps, taken = due - taken, due
        with poses.changed:
            positions, received = poses.xy.copy(), poses.received.copy()
        age = now - received
        is_stale = age > stale_after
        for i in np.nonzero(is_stale & ~was_stale)[0]:
            stale.append((now - started, int(i)))
            log(f"physfield fly: robot {i} pose {age[i]:.2f} s old: zero command")
        was_stale = is_stale
        newly_failed = (age > fail_after) & ~failed
        for i in np.nonzero(newly_failed)[0]:
            log(f"physfield fly: robot {i} unheard for {fail_after:g} s: failed")
        failed |= newly_failed
        for _ in range(steps * per_control):
            if pilot.finished:
                break
            pilot.sense(positions, failed)
            commands = pilot.decide()
        out = np.where(is_stale[:, None], 0.0, commands)
        _send(publishers, out)
        fresh = received[~is_stale]
        if len(fresh):
            latencies.append((time.monotonic() - fresh.max()) * 1e3)
        if f.on_sample is not None:
            f.on_sample(now - started, positions)
        if link.connected():
            lost_since = None
        elif lost_since is None:
            lost_since = now
        elif now - lost_since > stale_after:
            raise LinkLost("lost the Zenoh router or peer")
    return np.array(latencies), stale, missed
