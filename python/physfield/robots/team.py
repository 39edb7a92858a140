"""What ``fly`` needs of a team of robots, whatever carries their messages: the ``Team``
protocol (poses in, commands out, matched, connected, lockstep, close) and ``Mailbox``,
every robot's latest message, which a transport fills from its own threads and ``fly``
reads through its methods alone. Zenoh/ROS 2 (``ros_team.RosTeam``) and MAVLink
(``mavlink.MavlinkTeam``) are the transports (``cli/transports.py``)."""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Callable
from typing import Protocol

import numpy as np

from physfield.robots.clock import WALL, Clock

__all__ = ["Mailbox", "Team", "robots_text"]


def robots_text(robots: list[int]) -> str:
    """``5 robots (0–4)``, ``3 robots (1, 4–5)``, ``robot 2``: robots in one short phrase."""
    if len(robots) == 1:
        return f"robot {robots[0]}"
    runs: list[list[int]] = []
    for r in sorted(robots):
        if runs and r == runs[-1][-1] + 1:
            runs[-1].append(r)
        else:
            runs.append([r])
    parts = [f"{run[0]}–{run[-1]}" if len(run) > 1 else str(run[0]) for run in runs]
    shown = ", ".join(parts[:4]) + (", …" if len(parts) > 4 else "")
    return f"{len(robots)} robots ({shown})"


class Mailbox:
    """Every robot's latest message, a pair (a pose's x, y or a command's vx, vy): ``xy``,
    its ``stamp`` (ns; 0 for a message without one), when it was ``received`` (monotonic
    seconds on ``clock``, −∞ for never) and how many came (``count``). With ``physics_dt``
    each message is also kept by the physics steps done at its stamp (``by_step``), for
    lockstep.

    ``notify``: wake ``wait_for`` on every message. A real-time loop polls instead, so
    that hundreds of robots do not wake it hundreds of times a step."""

    def __init__(
        self,
        robots: int,
        what: str,
        physics_dt: float | None = None,
        notify: bool = True,
        clock: Clock = WALL,
    ) -> None:
        self.changed = threading.Condition()
        self.xy = np.zeros((robots, 2))
        self.stamp = np.zeros(robots, dtype=np.int64)
        self.received = np.full(robots, -math.inf)
        self.count = np.zeros(robots, dtype=np.int64)
        self.by_step: list[dict[int, tuple[float, float]]] = [{} for _ in range(robots)]
        self.what, self.dt, self.notify, self.clock = what, physics_dt, notify, clock

    def put(self, robot: int, x: float, y: float, stamp: int, received: float) -> None:
        """Robot ``robot``'s message; one that is not finite is dropped with a line."""
        if not (math.isfinite(x) and math.isfinite(y)):
            print(
                f"physfield: robot {robot}: {self.what} not finite; sample dropped", file=sys.stderr
            )
            return
        with self.changed:
            self.xy[robot] = x, y
            self.stamp[robot], self.received[robot] = stamp, received
            self.count[robot] += 1
            if self.dt is not None:
                self.by_step[robot][round(stamp / 1e9 / self.dt)] = (x, y)
            if self.notify:
                self.changed.notify_all()

    def receiver(self, robot: int) -> Callable[[tuple[float, ...], float], None]:
        """A transport's callback for robot ``robot``: ``(x, y[, stamp]), received``."""

        def receive(message: tuple[float, ...], received: float) -> None:
            stamp = int(message[2]) if len(message) > 2 else 0
            self.put(robot, message[0], message[1], stamp, received)

        return receive

    def wait_for(self, ready: Callable[[], bool], timeout: float) -> bool:
        """Until ``ready()`` (checked on every message, with ``notify``), or ``timeout`` s."""
        with self.changed:
            return self.changed.wait_for(ready, timeout)

    def poll(self, ready: Callable[[], bool], timeout: float) -> bool:
        """Until ``ready()`` (checked every 0.2 ms of ``clock``), or ``timeout`` s."""
        deadline = self.clock.now() + timeout
        while not ready():
            if self.clock.now() >= deadline:
                return False
            self.clock.sleep(0.0002)
        return True

    def heard_since(self, since: float) -> np.ndarray:
        """Per robot, whether a message came after ``since`` (−∞: ever); read without the
        lock, as a poll's test."""
        return self.received > since

    def latest(self) -> tuple[np.ndarray, np.ndarray]:
        """Every robot's latest message and when it was received, copied together."""
        with self.changed:
            return self.xy.copy(), self.received.copy()

    def has_step(self, robot: int, step: int) -> bool:
        """Whether robot ``robot``'s message at physics step ``step`` came (lockstep)."""
        return step in self.by_step[robot]

    def at_step(self, step: int) -> np.ndarray:
        """Every robot's message at physics step ``step``, which each has sent (lockstep)."""
        with self.changed:
            return np.array([s[step] for s in self.by_step])

    def take_step(self, robot: int, step: int) -> tuple[float, float]:
        """Robot ``robot``'s message at physics step ``step`` (which came), forgotten with
        the one before it (lockstep: the loop never looks back)."""
        with self.changed:
            self.by_step[robot].pop(step - 1, None)
            return self.by_step[robot].pop(step)


class Team(Protocol):
    """A team of robots as ``fly`` flies it: their poses come into ``poses`` (a ``Mailbox``
    made with the team), commands go out by ``send``."""

    @property
    def robots(self) -> int:
        """How many robots."""
        ...

    @property
    def lockstep(self) -> bool:
        """Whether the poses carry simulated time, one per physics step, and every step
        waits for every robot's (else real time)."""
        ...

    @property
    def poses(self) -> Mailbox:
        """Every robot's latest measured pose, stamped."""
        ...

    @property
    def lost(self) -> str:
        """What a lost link means here, as the flight's error says it."""
        ...

    def channels(self, robot: int) -> tuple[str, str]:
        """Where robot ``robot``'s poses come from and its commands go (topics, addresses),
        for errors and logs."""
        ...

    def send(self, commands: np.ndarray) -> None:
        """Every robot's velocity command, (robots, 2), m/s in the area's frame."""
        ...

    def unmatched(self, timeout: float) -> list[int]:
        """Waits at most ``timeout`` s until every robot can hear its commands (one sent
        before is lost); the robots that still cannot."""
        ...

    def connected(self) -> bool:
        """Whether the transport still reaches the robots (a lost router: false)."""
        ...

    def close(self) -> None:
        """Lets go of the transport."""
        ...
