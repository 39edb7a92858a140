"""MAVLink UAVs over the robot-bridge protocol, on 127.0.0.1: a real-time flight of five
stand-in vehicles close to ``simulate``'s episode, setpoints as pymavlink's own parser
reads them (velocity only, local NED, no vertical speed), zero setpoints for a silent
vehicle and for a second after Ctrl-C, and a lost vehicle side that stops the flight."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

import physfield as pf

pytest.importorskip("pymavlink")
os.environ.setdefault("MAVLINK20", "1")

from loopback import assert_loopback, free_ports
from pymavlink import mavutil
from test_robots import finished, started

from physfield.errors import ArgumentError
from physfield.robots.mavlink import FRAME_LOCAL_NED, VELOCITY_ONLY, robot_urls

WORLD = ["--preset", "coverage-30s", "--set", "controller.kind=coverage-field", "--seed", "4"]


@pytest.mark.parametrize("shared", [False, True], ids=["a-link-each", "one-shared-link"])
def test_five_stand_in_vehicles_fly_close_to_simulate(tmp_path: Path, shared: bool) -> None:
    port = free_ports(5)
    world = [*WORLD, "--set", "episode.duration=5", *(["--mavlink-shared"] if shared else [])]
    with started("robots", *world, "--mavlink", f"udpout:127.0.0.1:{port}") as vehicles:
        fly = ["fly", *world, "--mavlink", f"udpin:127.0.0.1:{port}", "--out", str(tmp_path)]
        with started(*fly) as flyer:
            assert_loopback(flyer)
            assert_loopback(vehicles)
            code, out, err = finished(flyer)
            assert code == 0, err
        assert finished(vehicles)[0] == 0
    flown = pf.Episode.load(tmp_path)
    cfg = pf.Config.preset("coverage-30s").with_overrides(
        {"controller.kind": "coverage-field", "episode.duration": 5.0}
    )
    ep = pf.simulate(cfg, None, seed=4)
    # The vehicles fly the way simulate's agents fly (all but one: on a busy machine one may
    # be pushed another way by a teammate or the noise; a frame swapped in the bridge turns
    # them all). How closely real time keeps to simulate is measured on a virtual clock
    # (test_team.py), where a busy machine cannot move it.
    flew = flown.trajectory[-1] - flown.trajectory[0]
    simulated = ep.trajectory[-1] - ep.trajectory[0]
    lengths = np.linalg.norm(flew, axis=1), np.linalg.norm(simulated, axis=1)
    cosines = (flew * simulated).sum(axis=1) / (lengths[0] * lengths[1])
    assert (cosines > 0.9).sum() >= len(cosines) - 1, (cosines, lengths)
    assert flown.coverage_m2 > 0.5 * ep.coverage_m2, (flown.coverage_m2, ep.coverage_m2)
    assert "loop latency" in out


class Vehicles:
    """Five vehicles in this process (PX4 heartbeats, still positions at 20 Hz) that
    record every setpoint pymavlink parses."""

    def __init__(self, port: int) -> None:
        self.links = [
            mavutil.mavlink_connection(f"udpout:127.0.0.1:{port + i}", source_system=i + 1)
            for i in range(5)
        ]
        for link in self.links:
            link.port.bind(("127.0.0.1", 0))
        self.setpoints: list[list[object]] = [[] for _ in range(5)]
        self.silent: set[int] = set()
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._run, args=(i,), daemon=True) for i in range(5)
        ]
        for t in self._threads:
            t.start()

    def _run(self, i: int) -> None:
        link, beat = self.links[i], 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if i not in self.silent:
                if now - beat >= 1.0:
                    link.mav.heartbeat_send(2, 12, 1, 0, 4)
                    beat = now
                link.mav.local_position_ned_send(
                    int(now * 1000) & 0xFFFFFFFF, 10.0, 3.0 + 3 * i, 0, 0, 0, 0
                )
            msg = link.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=True, timeout=0.05)
            while msg is not None:
                self.setpoints[i].append(msg)
                msg = link.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=False)

    def wait(self, count: int, flyer: subprocess.Popen[str], timeout: float = 30.0) -> None:
        """Until every vehicle has had ``count`` setpoints from ``flyer``, which must not
        stop first (its stderr says why it did)."""
        deadline = time.monotonic() + timeout
        while min(len(s) for s in self.setpoints) < count:
            if flyer.poll() is not None:
                raise AssertionError(f"fly stopped ({flyer.returncode}): {flyer.communicate()[1]}")
            assert time.monotonic() < deadline, [len(s) for s in self.setpoints]
            time.sleep(0.02)

    def close(self) -> None:
        if self._stop.is_set():
            return
        self._stop.set()
        for t in self._threads:
            t.join()
        for link in self.links:
            link.close()


@contextmanager
def vehicles(port: int) -> Iterator[Vehicles]:
    v = Vehicles(port)
    try:
        yield v
    finally:
        v.close()


def test_setpoints_are_velocity_only_and_zero_for_a_silent_vehicle_and_after_ctrl_c() -> None:
    port = free_ports(5)
    with vehicles(port) as team:
        fly = ["fly", *WORLD, "--mavlink", f"udpin:127.0.0.1:{port}", "--stale-after", "0.3"]
        with started(*fly) as flyer:
            team.wait(5, flyer)
            first = team.setpoints[1][2]
            assert first.type_mask == VELOCITY_ONLY == 3527  # type: ignore[attr-defined]
            assert first.coordinate_frame == FRAME_LOCAL_NED == 1  # type: ignore[attr-defined]
            assert first.vz == 0.0 and first.target_system == 2  # type: ignore[attr-defined]
            team.silent.add(3)
            time.sleep(1.5)
            silent = len(team.setpoints[3])
            team.wait(silent + 5, flyer)
            late = team.setpoints[3][-5:]
            assert all(m.vx == 0.0 and m.vy == 0.0 for m in late)  # type: ignore[attr-defined]
            moving = team.setpoints[0][-5:]
            assert any(m.vx != 0.0 or m.vy != 0.0 for m in moving)  # type: ignore[attr-defined]
            assert_loopback(flyer)
            before = len(team.setpoints[0])
            flyer.send_signal(signal.SIGINT)
            code, _, err = finished(flyer, 30)
        time.sleep(0.3)
    assert code == 130, err
    after = team.setpoints[0][before:]
    assert len(after) >= 5 and all(m.vx == 0.0 and m.vy == 0.0 for m in after[-5:])  # type: ignore[attr-defined]
    assert "robot 3 silent" in err


def test_a_killed_vehicle_side_stops_the_flight_in_a_few_lines() -> None:
    port = free_ports(5)
    world = [*WORLD, "--set", "episode.duration=30"]
    with (
        vehicles(port) as side,
        started("fly", *world, "--mavlink", f"udpin:127.0.0.1:{port}") as flyer,
    ):
        side.wait(3, flyer)  # flying: every vehicle has had setpoints
        side.close()  # then the vehicle side is gone, sockets and all
        code, _, err = finished(flyer, 60)
    assert code == 1, err
    assert "lost the MAVLink vehicles" in err and "sent zero commands to 5 robots" in err
    assert len(err.splitlines()) <= 3, err


def test_nothing_there_and_bad_urls_are_one_line(tmp_path: Path) -> None:
    port = free_ports(5)
    args = ["fly", *WORLD, "--mavlink", f"udpin:127.0.0.1:{port}", "--match-timeout", "0.5"]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 1 and len(result.stderr.splitlines()) == 1, result.stderr
    assert "no robot hears its commands" in result.stderr
    with pytest.raises(ArgumentError, match="must be udpin:HOST:PORT"):
        robot_urls("udp//nowhere", 5, False)
    with pytest.raises(ArgumentError, match="needs --mavlink-shared"):
        robot_urls("/dev/ttyUSB0", 5, False)
    assert robot_urls("udpin:127.0.0.1:14540", 3, False) == [
        "udpin:127.0.0.1:14540",
        "udpin:127.0.0.1:14541",
        "udpin:127.0.0.1:14542",
    ]
    bad = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "fly", "--mavlink", "udpin:x:1", "--sim-time"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "drop --sim-time" in bad.stderr


def test_gps_positions_land_on_the_lon_lat_areas_own_plane() -> None:
    import json
    from importlib import resources

    from physfield.robots.mavlink import _lonlat_projection

    cfg = pf.Config.preset("field-30s")
    project = _lonlat_projection(cfg)
    assert project is not None and _lonlat_projection(pf.Config.preset("paper")) is None
    shape = resources.files("physfield").joinpath("presets", "areas", "field.geojson")
    geometry = json.loads(shape.read_text())
    geometry = geometry.get("geometry", geometry)
    if geometry.get("type") == "FeatureCollection":
        geometry = geometry["features"][0]["geometry"]
    ring = (
        geometry["coordinates"][0]
        if geometry["type"] == "Polygon"
        else geometry["coordinates"][0][0]
    )
    xy = [project(lon, lat) for lon, lat in ring]
    xs, ys = [p[0] for p in xy], [p[1] for p in xy]
    # The outline's vertices span the area exactly, from its corner.
    assert abs(min(xs)) < 1e-6 and abs(min(ys)) < 1e-6
    assert abs(max(xs) - cfg.area.width) < 1e-6 and abs(max(ys) - cfg.area.height) < 1e-6
