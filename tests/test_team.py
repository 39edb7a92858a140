"""The robot-bridge protocol without a network: ``fly`` flies any ``Team``. A team of
PhysField's own bodies in this process, in lockstep, is flown exactly as ``simulate`` flies
the episode; a silent robot is failed and commanded zero. In real time the same bodies fly
on a virtual clock, so staleness, storms of silence and their lines are measured in
simulated seconds: the same on any machine, however busy."""

from __future__ import annotations

import time

import numpy as np

import physfield as pf
from physfield import _core
from physfield.robots.clock import VirtualClock
from physfield.robots.fly import fly
from physfield.robots.team import Mailbox, Team


class BodiesTeam:
    """Episode ``seed``'s bodies as a team: each command steps them one control interval,
    every physics step's pose posted, stamped with simulated time (as ``robots`` does)."""

    def __init__(self, cfg: pf.Config, seed: int, silent: int | None = None) -> None:
        self.dt = cfg.episode.physics_dt
        self.per_control = round(cfg.episode.control_interval / self.dt)
        self.steps = round(cfg.episode.duration / self.dt)
        self.bodies = _core.Bodies(cfg.core(), seed)
        self.silent = silent
        self._poses = self._mailbox(cfg)
        self.done = 0
        self.sent: list[np.ndarray] = []
        self._post(self.bodies.starts)

    def _mailbox(self, cfg: pf.Config) -> Mailbox:
        """Poses kept by the physics step at their stamp, for lockstep."""
        return Mailbox(cfg.agents.count, "pose", self.dt)

    def _post(self, positions: np.ndarray) -> None:
        for i, (x, y) in enumerate(positions):
            if i != self.silent or self.done == 0:
                self._poses.put(i, x, y, round(self.done * self.dt * 1e9), time.monotonic())

    @property
    def robots(self) -> int:
        return len(self.bodies.starts)

    @property
    def lockstep(self) -> bool:
        return True

    @property
    def poses(self) -> Mailbox:
        return self._poses

    @property
    def lost(self) -> str:
        return "lost the bodies"

    def channels(self, robot: int) -> tuple[str, str]:
        return f"robot {robot} poses", f"robot {robot} commands"

    def send(self, commands: np.ndarray) -> None:
        self.sent.append(commands.copy())
        for _ in range(self.per_control):
            if self.done == self.steps:
                return
            self.bodies.step(commands)
            self.done += 1
            self._post(self.bodies.positions())

    def unmatched(self, timeout: float) -> list[int]:
        return []

    def connected(self) -> bool:
        return True

    def close(self) -> None:
        pass


def test_fly_on_any_team_in_lockstep_is_simulate_bit_for_bit() -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 4.0})
    genome = np.random.default_rng(3).standard_normal(pf.genome_size(cfg))
    team: Team = BodiesTeam(cfg, seed=5)
    flown = fly(cfg, genome, 5, team, log=lambda _: None).episode
    ep = pf.simulate(cfg, genome, seed=5)
    bits = np.testing.assert_array_equal
    bits(flown.trajectory.view(np.uint64), ep.trajectory.view(np.uint64))
    bits(flown.field_weights.view(np.uint64), ep.field_weights.view(np.uint64))
    assert flown.coverage_m2 == ep.coverage_m2


def test_a_silent_robot_is_failed_and_commanded_zero() -> None:
    cfg = pf.Config.preset("coverage-30s").with_overrides(
        {"episode.duration": 1.0, "controller.kind": "coverage-field"}
    )
    team = BodiesTeam(cfg, seed=2, silent=1)
    lines: list[str] = []
    result = fly(cfg, None, 2, team, stale_after=0.05, log=lines.append)
    assert [robot for _, robot in result.stale] == [1]
    assert any("robot 1 silent" in line for line in lines)
    assert all(np.all(sent[1] == 0.0) for sent in team.sent[1:])
    assert np.any(np.hypot(*team.sent[1][0].T) > 0.0)  # the others fly on
    assert np.all(team.sent[-1] == 0.0)  # and stop at the end


def test_advance_is_sense_then_decide_for_each_step() -> None:
    cfg = pf.Config.preset("coverage-30s").with_overrides(
        {"episode.duration": 2.0, "controller.kind": "coverage-field"}
    )
    one, many = (_core.Pilot(cfg.core(), None, 4) for _ in range(2))
    positions = one.positions() + 0.3
    failed = np.zeros(cfg.agents.count, dtype=bool)
    failed[2] = True
    one.decide()
    many.decide()
    for _ in range(7):
        one.sense(positions, failed)
        expected = one.decide()
    got = many.advance(positions, failed, 7)
    np.testing.assert_array_equal(got.view(np.uint64), expected.view(np.uint64))
    assert many.step == one.step == 7
    # Past the end it stops: the episode is flown and the last commands stand.
    many.advance(positions, failed, 10_000)
    assert many.finished and many.step == round(2.0 / cfg.episode.physics_dt)


def test_the_live_view_gets_the_field_and_coverage_about_once_a_second() -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 3.5})
    genome = np.random.default_rng(3).standard_normal(pf.genome_size(cfg))
    seen: list[tuple[float, np.ndarray | None, np.ndarray, float]] = []

    def grids(t: float, pilot: _core.Pilot) -> None:
        visits, m2, _fraction = pilot.coverage()
        seen.append((t, pilot.field_weights(), visits.copy(), m2))
        assert pilot.generators.shape == (len(pilot.field_weights()), 2)  # type: ignore[arg-type]

    flown = fly(cfg, genome, 5, BodiesTeam(cfg, 5), on_grids=grids).episode
    assert [round(t, 6) for t, *_ in seen] == [0.0, 1.0, 2.0, 3.0]
    # What the live view saw is what the episode recorded at that moment.
    at = {round(float(t), 6): k for k, t in enumerate(flown.times)}
    for t, weights, visits, m2 in seen:
        assert m2 == flown.coverage_curve[at[round(t, 6)]]
        row = np.searchsorted(flown.field_times, t, side="right") - 1
        np.testing.assert_array_equal(weights, flown.field_weights[row])
        assert visits.shape == flown.visits.shape


class RealtimeTeam(BodiesTeam):
    """The same bodies in real time on a virtual clock, as ``physfield robots`` plays them:
    stepped every physics step with the latest command, each pose published every control
    interval; robots in ``silent`` stop publishing from ``silent_from`` seconds on."""

    def __init__(
        self,
        cfg: pf.Config,
        seed: int,
        silent: set[int] | frozenset[int] = frozenset(),
        silent_from: float = 0.0,
    ) -> None:
        self.clock = VirtualClock()
        self.quiet, self.silent_from = set(silent), silent_from
        self.commands = np.zeros((cfg.agents.count, 2))
        super().__init__(cfg, seed)
        self.clock.every(self.dt, self._step, first=self.dt)

    def _mailbox(self, cfg: pf.Config) -> Mailbox:
        """The latest pose, received on the virtual clock, polled (as a real-time team's)."""
        return Mailbox(cfg.agents.count, "pose", notify=False, clock=self.clock)

    @property
    def lockstep(self) -> bool:
        return False

    def _post(self, positions: np.ndarray) -> None:
        t = self.clock.now()
        for i, (x, y) in enumerate(positions):
            if i not in self.quiet or t < self.silent_from:
                self._poses.put(i, x, y, round(t * 1e9), t)

    def _step(self, t: float) -> None:
        if self.done == self.steps:
            return
        self.bodies.step(self.commands)
        self.done += 1
        if self.done % self.per_control == 0:
            self._post(self.bodies.positions())

    def send(self, commands: np.ndarray) -> None:
        self.sent.append(commands.copy())
        self.commands = commands.copy()


def coverage_field(duration: float, **more: object) -> pf.Config:
    return pf.Config.preset("coverage-30s").with_overrides(
        {"episode.duration": duration, "controller.kind": "coverage-field", **more}
    )


def test_a_realtime_flight_on_a_virtual_clock_flies_as_simulate_does_every_time() -> None:
    cfg = coverage_field(5.0)
    flights = [fly(cfg, None, 4, RealtimeTeam(cfg, 4), log=print) for _ in range(2)]
    first, again = (f.episode for f in flights)
    # Virtual time: the same flight every time, on any machine.
    np.testing.assert_array_equal(first.trajectory, again.trajectory)
    assert flights[0].missed_steps == 0 and flights[0].stale == []
    # Real time a step behind the robots, as on hardware: where simulate's agents fly, and
    # within a cell or two of their coverage (1 m cells).
    ep = pf.simulate(cfg, None, seed=4)
    flew = first.trajectory[-1] - first.trajectory[0]
    simulated = ep.trajectory[-1] - ep.trajectory[0]
    lengths = np.linalg.norm(flew, axis=1), np.linalg.norm(simulated, axis=1)
    cosines = (flew * simulated).sum(axis=1) / (lengths[0] * lengths[1])
    assert np.all(cosines > 0.9), cosines
    assert abs(first.coverage_m2 - ep.coverage_m2) <= 0.1 * ep.coverage_m2
    # Pose received to command sent: the loop's poll, a fraction of a millisecond.
    assert 0.0 <= flights[0].latencies_ms.max() < 1.0


def test_a_robot_silent_in_real_time_gets_zero_and_one_line() -> None:
    cfg = coverage_field(3.0)
    team = RealtimeTeam(cfg, 1, silent={2}, silent_from=1.0)
    lines: list[str] = []
    result = fly(cfg, None, 1, team, stale_after=0.3, fail_after=5.0, log=lines.append)
    assert [robot for _, robot in result.stale] == [2]
    ((t, _),) = result.stale
    # Stale once its last pose (the last before 1 s) is 0.3 s old: at the first step then.
    ci = cfg.episode.control_interval
    assert 1.3 - ci < t <= 1.3 + ci, t
    assert lines == [line for line in lines if "robot 2 silent" in line] and len(lines) == 1
    late = [sent[2] for sent in team.sent[-10:]]
    assert all(np.all(c == 0.0) for c in late)
    speeds = [np.hypot(*sent[1]) for sent in team.sent[5:-1]]
    assert 0.0 < max(speeds) <= cfg.agents.max_speed + 1e-12  # clipped to max_speed


def test_a_storm_of_silence_is_a_line_per_event() -> None:
    cfg = coverage_field(3.0, **{"agents.count": 50})
    team = RealtimeTeam(cfg, 1, silent=set(range(50)), silent_from=1.0)
    lines: list[str] = []
    fly(cfg, None, 1, team, fail_after=0.8, log=lines.append)
    assert len(lines) == 2, lines  # stale, then failed: one line each
    assert "50 robots (0–49) silent" in lines[0] and "zero commands" in lines[0]
    assert "50 robots (0–49) unheard 0.8 s: failed" in lines[1]
