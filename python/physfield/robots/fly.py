"""``physfield fly``: a PhysField controller flying a team of robots (docs/robots.md).

The team is any ``Team`` (``team.py``): ROS 2 robots over Zenoh (``ros_team.RosTeam``) to
begin with. The controller is the one ``simulate`` runs, fed the measured poses
(``_core.Pilot``), once per control step.

Safety: no robot hearing its commands within ``match_timeout`` stops the flight before
anything is sent (some not hearing is reported, and the flight goes on); a robot whose pose
is older than ``stale_after`` gets a zero command; one unheard for ``fail_after`` is failed
for the controller (its teammates replan around it as around any failure); commands are
clipped to ``agents.max_speed``; Ctrl-C, a lost router or peer, and any error send zero
commands to every robot before the call returns or raises. Reports are one line per event
(``5 robots (0–4) silent 0.57 s: zero commands``), at most one a second, the cause first.

Real time is the clock of the team's mailbox: the wall clock, or a ``VirtualClock`` that a
test drives, on which a flight takes no wall time and gives the same lines anywhere.

In lockstep (a team whose ``lockstep`` is true) the robots' poses carry simulated time, one
per physics step, and each step waits for every working robot's pose before it goes on: a
robot silent for ``stale_after`` seconds of wall time is failed. Against ``physfield robots`` in
lockstep this reproduces ``simulate`` bit for bit.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from physfield import _core
from physfield.config import Config
from physfield.episode import Episode, parse_obstacles
from physfield.robots.clock import WALL, Clock
from physfield.robots.team import Team, robots_text

__all__ = ["FlyResult", "LinkLost", "fly"]


# Reports of robots going stale or failing: at most one line a second.
REPORT_EVERY = 1.0


class LinkLost(ConnectionError):
    """The transport lost its router or peer."""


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


@dataclass
class _Flight:
    """What both loops fly with."""

    cfg: Config
    pilot: Any
    team: Team
    stale_after: float
    fail_after: float
    on_sample: Callable[[float, np.ndarray], None] | None
    log: Callable[[str], None]
    on_grids: Callable[[float, Any], None] | None = None
    clock: Clock = WALL
    grids_at: float = -math.inf
    per_control: int = field(init=False)

    def __post_init__(self) -> None:
        self.per_control = max(
            1, round(self.cfg.episode.control_interval / self.cfg.episode.physics_dt)
        )

    def sampled(self, t: float, positions: np.ndarray) -> None:
        """The live view's calls for a control step at ``t`` (flight seconds)."""
        if self.on_sample is not None:
            self.on_sample(t, positions)
        if self.on_grids is not None and t - self.grids_at >= 1.0:
            self.on_grids(t, self.pilot)
            self.grids_at = t


def fly(
    cfg: Config,
    genome: np.ndarray | None,
    seed: int,
    team: Team,
    *,
    stale_after: float = 0.5,
    fail_after: float = 5.0,
    first_pose_timeout: float = 10.0,
    match_timeout: float = 10.0,
    on_sample: Callable[[float, np.ndarray], None] | None = None,
    log: Callable[[str], None] = lambda line: print(line, file=sys.stderr, flush=True),
    on_map: Callable[[tuple[Any, ...]], None] | None = None,
    on_grids: Callable[[float, Any], None] | None = None,
) -> FlyResult:
    """Flies one episode of ``cfg`` (its duration) on ``team``, in lockstep or real time as
    the team says (real time on its mailbox's clock). ``on_map(obstacles)`` is called once
    with the episode's map, ``on_sample(t, positions)`` every control step and
    ``on_grids(t, pilot)`` about
    once a second (the live view: the pilot's field and coverage). Raises
    ``LinkLost`` or ``TimeoutError`` after sending zero commands, and ``ConnectionError``
    before sending anything when no robot hears its commands."""
    n = cfg.agents.count
    poses = team.poses
    zero = np.zeros((n, 2))
    # A command sent before a robot's subscription is matched is lost: wait for them, and
    # fly no team that hears nothing.
    unheard = team.unmatched(match_timeout)
    if len(unheard) == n:
        raise ConnectionError(
            f"no robot hears its commands after {match_timeout:g} s ({team.channels(0)[1]} … "
            f"unmatched): is the team up, on the same --domain and --distro?"
        )
    if unheard:
        log(
            f"physfield fly: {robots_text(unheard)} hear no commands after {match_timeout:g} s "
            f"({team.channels(unheard[0])[1]} …): flying the others"
        )
    lockstep, clock = team.lockstep, poses.clock
    started = clock.now()
    try:

        def first() -> bool:
            if lockstep:
                return all(poses.has_step(i, 0) for i in range(n))
            return bool(poses.heard_since(-math.inf).all())

        if not poses.poll(first, first_pose_timeout):
            unheard = np.nonzero(~poses.heard_since(-math.inf))[0]
            silent = [team.channels(int(i))[0] for i in unheard]
            raise TimeoutError(f"no pose in {first_pose_timeout:g} s from {', '.join(silent)}")
        starts = poses.at_step(0) if lockstep else poses.latest()[0]
        pilot = _core.Pilot(cfg.core(), genome, seed, starts)
        if on_map is not None:
            on_map(parse_obstacles(pilot.obstacles()))
        flight = _Flight(cfg, pilot, team, stale_after, fail_after, on_sample, log, on_grids, clock)
        result = _lockstep(flight) if lockstep else _realtime(flight)
    except BaseException as err:
        team.send(zero)
        cause = str(err) or type(err).__name__
        log(f"physfield fly: {cause}; sent zero commands to {n} robots")
        raise
    team.send(zero)
    wall = clock.now() - started
    record = pilot.finish()
    episode = Episode.from_core(record, cfg, genome, seed, wall)
    return FlyResult(episode, *result)


def _lockstep(f: _Flight) -> tuple[np.ndarray, list[tuple[float, int]], int]:
    pilot, poses, dt = f.pilot, f.team.poses, f.cfg.episode.physics_dt
    n = f.cfg.agents.count
    failed = np.zeros(n, dtype=bool)
    last = pilot.positions()
    stale: list[tuple[float, int]] = []
    step = 0
    commands = pilot.decide()
    while not pilot.finished:
        if step % f.per_control == 0:
            f.team.send(np.where(failed[:, None], 0.0, commands))
            f.sampled(step * dt, last)
        done = step + 1

        def arrived(done: int = done) -> bool:
            return all(failed[i] or poses.has_step(i, done) for i in range(n))

        if not poses.wait_for(arrived, f.stale_after):
            if not f.team.connected():
                raise LinkLost(f.team.lost)
            silent = [i for i in range(n) if not failed[i] and not poses.has_step(i, done)]
            for i in silent:
                failed[i] = True
                stale.append((done * dt, i))
            f.log(
                f"physfield fly: {robots_text(silent)} silent {f.stale_after:g} s: "
                "failed, zero commands"
            )
        for i in range(n):
            if not failed[i]:
                last[i] = poses.take_step(i, done)
        commands = pilot.advance(last, failed, 1)
        step = done
    return np.zeros(0), stale, 0


def _realtime(f: _Flight) -> tuple[np.ndarray, list[tuple[float, int]], int]:
    pilot, poses, team, clock = f.pilot, f.team.poses, f.team, f.clock
    n = f.cfg.agents.count
    period = f.cfg.episode.control_interval
    failed = np.zeros(n, dtype=bool)
    was_stale = np.zeros(n, dtype=bool)
    stale: list[tuple[float, int]] = []
    latencies: list[float] = []
    missed = taken = 0
    lost_since: float | None = None
    started = clock.now()
    reports = _Reports(f.log, f.fail_after)
    commands = pilot.decide()
    team.send(commands)
    while not pilot.finished:
        # Control step k is due k control intervals after the start. The loop wakes half an
        # interval before, and takes it as soon as every robot not stale has sent a pose
        # since (at most half an interval after it is due): it falls into step with the
        # robots' publishing, so a pose waits for the loop only as long as the loop takes,
        # and the controller's clock keeps the wall clock's.
        due_at = started + (taken + 1) * period
        clock.sleep(due_at - period / 2 - clock.now())
        skip = failed | was_stale

        def fresh(since: float = clock.now(), skip: np.ndarray = skip) -> bool:
            return bool(np.all(skip | poses.heard_since(since)))

        poses.poll(fresh, max(0.0, due_at + period / 2 - clock.now()))
        now = clock.now()
        # A step whose whole slot passed while the loop was late is missed: it is flown now,
        # with the next one, and counted.
        due = max(taken + 1, int((now - started) / period))
        missed += due - taken - 1
        steps, taken = due - taken, due
        positions, received = poses.latest()
        age = now - received
        is_stale = age > f.stale_after
        for i in np.nonzero(is_stale & ~was_stale)[0]:
            stale.append((now - started, int(i)))
            reports.add("stale", int(i), float(age[i]))
        was_stale = is_stale
        newly_failed = (age > f.fail_after) & ~failed
        for i in np.nonzero(newly_failed)[0]:
            reports.add("failed", int(i), float(age[i]))
        failed |= newly_failed
        commands = pilot.advance(positions, failed, steps * f.per_control)
        team.send(np.where(is_stale[:, None], 0.0, commands))
        fresh_poses = received[~is_stale]
        if len(fresh_poses):
            latencies.append((clock.now() - fresh_poses.max()) * 1e3)
        f.sampled(now - started, positions)
        if team.connected():
            lost_since = None
            reports.flush(now)
        elif lost_since is None:
            lost_since = now
        elif now - lost_since > f.stale_after:
            raise LinkLost(f.team.lost)
    reports.flush(math.inf)
    return np.array(latencies), stale, missed


class _Reports:
    """Robots going stale or failing, gathered into a line per event, at most one line
    every ``REPORT_EVERY`` seconds; held back while the link is down (its loss is the
    cause, and is reported instead)."""

    def __init__(self, log: Callable[[str], None], fail_after: float) -> None:
        self.log, self.fail_after = log, fail_after
        self.pending: dict[str, dict[int, float]] = {"stale": {}, "failed": {}}
        self.last = -math.inf

    def add(self, event: str, robot: int, age: float) -> None:
        self.pending[event][robot] = age

    def flush(self, now: float) -> None:
        if now - self.last < REPORT_EVERY or not any(self.pending.values()):
            return
        parts = []
        stale, failed = self.pending["stale"], self.pending["failed"]
        if stale:
            parts.append(
                f"{robots_text(list(stale))} silent {max(stale.values()):.2f} s: zero commands"
            )
        if failed:
            parts.append(f"{robots_text(list(failed))} unheard {self.fail_after:g} s: failed")
        self.log("physfield fly: " + "; ".join(parts))
        self.pending = {"stale": {}, "failed": {}}
        self.last = now
