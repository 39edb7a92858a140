"""The clock a real-time flight keeps: the wall clock, or a virtual one that a test (or a
replay) drives. ``fly`` and the mailboxes read time and wait only through a ``Clock`` (and
the stand-ins pace their steps by one), so a flight on a ``VirtualClock`` takes no wall
time, and gives the same commands and the same lines on any machine, however busy."""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from typing import Protocol

__all__ = ["WALL", "Clock", "VirtualClock", "WallClock"]


class Clock(Protocol):
    """Seconds that only go forward, and a way to wait for them."""

    def now(self) -> float:
        """Seconds since some fixed moment."""
        ...

    def sleep(self, seconds: float) -> None:
        """Waits ``seconds`` (nothing for 0 or less)."""
        ...


class WallClock:
    """The machine's monotonic clock."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


WALL = WallClock()


class VirtualClock:
    """Time that passes only when someone waits: ``sleep(s)`` moves it on by ``s`` at once,
    first running, in time order, each callback ``every`` set up that falls due on the way
    (a stand-in robot publishing its pose at its rate, say), with the clock at its time.
    Everything runs in the caller's thread."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = start
        self._due: list[tuple[float, int, int, float, float, Callable[[float], None]]] = []
        self._order = itertools.count()

    def now(self) -> float:
        return self._now

    def every(
        self, period: float, tick: Callable[[float], None], first: float | None = None
    ) -> None:
        """Calls ``tick(t)`` at ``first`` (now, by default) and every ``period`` s after,
        each time at ``first + k · period`` (no drift)."""
        if period <= 0:
            raise ValueError(f"period must be positive, got {period}")
        start = self._now if first is None else first
        heapq.heappush(self._due, (start, next(self._order), 0, start, period, tick))

    def sleep(self, seconds: float) -> None:
        until = self._now + max(seconds, 0.0)
        while self._due and self._due[0][0] <= until:
            at, _, k, start, period, tick = heapq.heappop(self._due)
            self._now = max(self._now, at)
            tick(at)
            heapq.heappush(
                self._due, (start + (k + 1) * period, next(self._order), k + 1, start, period, tick)
            )
        self._now = until
