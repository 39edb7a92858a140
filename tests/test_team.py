"""The robot-bridge protocol without a network: ``fly`` flies any ``Team``. A team of
PhysField's own bodies in this process, in lockstep, is flown exactly as ``simulate`` flies
the episode; a silent robot is failed and commanded zero."""

from __future__ import annotations

import time

import numpy as np

import physfield as pf
from physfield import _core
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
        self._poses = Mailbox(cfg.agents.count, "pose", self.dt)
        self.done = 0
        self.sent: list[np.ndarray] = []
        self._post(self.bodies.starts)

    def _post(self, positions: np.ndarray) -> None:
        for i, (x, y) in enumerate(positions):
            if i != self.silent or self.done == 0:
                self._poses.put(i, x, y, round(self.done * self.dt * 1e9), time.monotonic())

    @property
    def robots(self) -> int:
        return len(self.bodies.starts)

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
    flown = fly(cfg, genome, 5, team, lockstep=True, log=lambda _: None).episode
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
    result = fly(cfg, None, 2, team, lockstep=True, stale_after=0.05, log=lines.append)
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

    flown = fly(cfg, genome, 5, BodiesTeam(cfg, 5), lockstep=True, on_grids=grids).episode
    assert [round(t, 6) for t, *_ in seen] == [0.0, 1.0, 2.0, 3.0]
    # What the live view saw is what the episode recorded at that moment.
    at = {round(float(t), 6): k for k, t in enumerate(flown.times)}
    for t, weights, visits, m2 in seen:
        assert m2 == flown.coverage_curve[at[round(t, 6)]]
        row = np.searchsorted(flown.field_times, t, side="right") - 1
        np.testing.assert_array_equal(weights, flown.field_weights[row])
        assert visits.shape == flown.visits.shape
