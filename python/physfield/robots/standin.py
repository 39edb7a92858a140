"""``physfield robots``: a stand-in team for trying ``fly`` without hardware. PhysField's
own physics plays the robots (an episode's map, start positions and failures,
``_core.Bodies``); each publishes its ``PoseStamped`` and obeys its ``Twist`` topic in
rmw_zenoh's wire format.

In real time the bodies step at the physics rate on the wall clock, poses go out every
control interval stamped with the wall clock, and a robot whose last command is older
than ``stale_after`` stops (a robot's own fail-safe). In lockstep every physics step's
poses go out stamped with simulated time, and each control step waits for one new command
per working robot: with ``fly --sim-time`` this is ``simulate``, bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator

import numpy as np

from physfield import _core
from physfield.config import Config
from physfield.robots import ros
from physfield.robots.clock import WALL, Clock
from physfield.robots.link import Link, LinkOptions, wait_matched
from physfield.robots.team import Mailbox

__all__ = ["EpisodeBodies", "paced", "play_robots"]


class EpisodeBodies:
    """Episode ``seed``'s bodies, stepped from outside one physics step at a time, each
    agent failing when the seed fails it (as ``simulate`` fails them); ``working`` says who
    still is."""

    def __init__(self, cfg: Config, seed: int, log: Callable[[str], None], noun: str) -> None:
        self.bodies = _core.Bodies(cfg.core(), seed)
        self.dt = cfg.episode.physics_dt
        self.failure_times = np.nan_to_num(self.bodies.failure_times, nan=math.inf)
        self.working = np.ones(cfg.agents.count, dtype=bool)
        self.done = 0
        self.log, self.noun = log, noun

    @property
    def starts(self) -> np.ndarray:
        """The exact starts, as the episode's controller sees them (the bodies hold floats)."""
        return self.bodies.starts

    def step(self, commands: np.ndarray) -> np.ndarray:
        """One physics step tracking ``commands``; the positions after it."""
        self.bodies.step(commands)
        self.done += 1
        t = self.done * self.dt
        for i in np.nonzero(self.working & (t >= self.failure_times))[0]:
            self.bodies.fail(int(i))
            self.working[i] = False
            self.log(f"physfield robots: {self.noun} {i} fails at {t:.2f} s")
        return self.bodies.positions()


def paced(steps: int, dt: float, clock: Clock | None = WALL) -> Iterator[int]:
    """Physics steps 0 … ``steps`` − 1, each begun ``dt`` after the one before on ``clock``
    (late ones at once, catching up); without a clock, at once (lockstep, paced by the
    commands instead). The one pacing loop of both stand-ins."""
    next_at = clock.now() if clock is not None else 0.0
    for step in range(steps):
        yield step
        if clock is not None:
            next_at += dt
            clock.sleep(next_at - clock.now())


def play_robots(
    cfg: Config,
    seed: int,
    options: LinkOptions,
    command_timeout: float = 10.0,
    log: Callable[[str], None] = print,
) -> np.ndarray:
    """Plays episode ``seed`` of ``cfg`` for its duration on the topics of ``options``, in
    lockstep or real time as they say; returns the trajectory flown, (T, robots, 2), one
    row per control interval and the start."""
    options.topics(cfg.agents.count)  # refused before the session opens
    link = options.open("physfield_robots")
    try:
        return _play(cfg, seed, link, options, command_timeout, log)
    finally:
        link.close()


def _play(
    cfg: Config,
    seed: int,
    link: Link,
    options: LinkOptions,
    command_timeout: float,
    log: Callable[[str], None],
) -> np.ndarray:
    lockstep, stale_after = options.lockstep, options.stale_after
    n = cfg.agents.count
    pose_topics, cmd_topics = options.topics(n)
    dt = cfg.episode.physics_dt
    per_control = max(1, round(cfg.episode.control_interval / dt))
    steps = round(cfg.episode.duration / dt)
    bodies = EpisodeBodies(cfg, seed, log, "robot")
    working = bodies.working
    commands = Mailbox(n, "command")
    for i, topic in enumerate(cmd_topics):
        link.subscribe(topic, ros.TWIST, ros.decode_twist, commands.receiver(i))
    publishers = [link.publisher(topic, ros.POSE) for topic in pose_topics]
    wait_matched(publishers, options.match_timeout)

    def publish(positions: np.ndarray, stamp_ns: int) -> None:
        for i in np.nonzero(working)[0]:
            publishers[i].put(ros.encode_pose(positions[i, 0], positions[i, 1], stamp_ns))

    def stamp(done: int) -> int:
        return round(done * dt * 1e9) if lockstep else time.time_ns()

    positions = bodies.starts
    trajectory = [positions.copy()]
    publish(positions, stamp(0))
    for step in paced(steps, dt, None if lockstep else WALL):
        if lockstep and step % per_control == 0:
            wanted = step // per_control + 1

            def answered(wanted: int = wanted) -> bool:
                return bool(np.all(commands.count[working] >= wanted))

            with commands.changed:
                if not commands.changed.wait_for(answered, command_timeout):
                    raise TimeoutError(f"no command in {command_timeout:g} s at step {step}")
        with commands.changed:
            now = time.monotonic()
            current = commands.xy.copy()
            if not lockstep:
                current[now - commands.received > stale_after] = 0.0
        positions = bodies.step(current)
        done = step + 1
        if lockstep or done % per_control == 0:
            publish(positions, stamp(done))
        if done % per_control == 0:
            trajectory.append(np.where(working[:, None], positions, np.nan))
    return np.array(trajectory)
