"""Robots in the loop (docs/robots.md): rmw_zenoh's wire format against the golden strings
of its design document, CDR round trips, and real processes on 127.0.0.1 — lockstep
identity with ``simulate``, stale poses zeroed, zero commands on Ctrl-C and on a killed
router, malformed payloads survived, bad input refused on one line. Every process a test
starts is stopped, even on failure, and every socket it opens is checked to be loopback."""

from __future__ import annotations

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

zenoh = pytest.importorskip("zenoh")

from loopback import assert_loopback, free_ports  # noqa: E402

from physfield.robots import ros  # noqa: E402
from physfield.robots.link import Link  # noqa: E402

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
ROOT = Path(__file__).resolve().parents[1]


def test_keys_and_tokens_are_the_design_documents() -> None:
    # The examples of rmw_zenoh's docs/design.md, character for character.
    assert ros.type_hash("std_msgs/msg/String") == STRING_HASH
    assert (
        ros.topic_key(0, "chatter", "std_msgs/msg/String")
        == f"0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    )
    assert (
        ros.topic_key(0, "/robot1/chatter", "std_msgs/msg/String")
        == f"0/robot1/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    )
    zid = "aac3178e146ba6f1fc6e6a4085e77f21"
    assert ros.node_token(2, zid, 0, "listener") == f"@ros2_lv/2/{zid}/0/0/NN/%/%/listener"
    assert ros.entity_token(2, zid, 0, 10, "MS", "listener", "chatter", "std_msgs/msg/String") == (
        f"@ros2_lv/2/{zid}/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
        f"{STRING_HASH}/::,10:,:,:,,"
    )
    talker = "8b20917502ee955ac4476e0266340d5c"
    token = ros.entity_token(
        2, talker, 0, 10, "MP", "talker", "chatter", "std_msgs/msg/String", "::,7:,:,:,,"
    )
    assert token == (
        f"@ros2_lv/2/{talker}/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/"
        f"{STRING_HASH}/::,7:,:,:,,"
    )
    assert ros.topic_key(0, "/uav1/cmd_vel", ros.TWIST, "*") == (
        "0/uav1/cmd_vel/geometry_msgs::msg::dds_::Twist_/*"
    )


def test_attachments_are_33_bytes_as_the_design_document_lays_them_out() -> None:
    # 8 bytes sequence number and 8 bytes ns timestamp, little-endian; the GID's length
    # (16) in one byte; the GID.
    gid = bytes(range(16))
    data = ros.Attachment(1, 1_700_000_000_000_000_000, gid).encode()
    assert data == bytes.fromhex("010000000000000000002a36fe9c971710") + gid
    assert ros.Attachment.decode(data) == ros.Attachment(1, 1_700_000_000_000_000_000, gid)
    with pytest.raises(ValueError):
        ros.Attachment.decode(data[:-1])


def test_cdr_round_trips_for_both_messages() -> None:
    twist = ros.encode_twist(0.25, -1.5)
    assert twist[:4] == bytes([0, 1, 0, 0])  # CDR little-endian header
    assert ros.decode_twist(twist) == (0.25, -1.5)
    pose = ros.encode_pose(12.919820190, 4.5, 1_234_567_890_123)
    assert pose[:4] == bytes([0, 1, 0, 0])
    assert ros.decode_pose(pose) == (12.919820190, 4.5, 1_234_567_890_123)
    with pytest.raises(ValueError, match="malformed geometry_msgs/msg/PoseStamped"):
        ros.decode_pose(b"\x00\x01\x00\x00garbage")
    with pytest.raises(ValueError, match="malformed geometry_msgs/msg/Twist"):
        ros.decode_twist(twist[:-1])


def test_the_hand_laid_cdr_is_rosbags_byte_for_byte() -> None:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    for frame in ["map", "", "odom", "a_longer_frame_name"]:
        stamp = t["builtin_interfaces/msg/Time"](sec=12, nanosec=345)
        header = t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=1.5, y=-2.25, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        theirs = bytes(store.serialize_cdr(t[ros.POSE](header=header, pose=pose), ros.POSE))
        assert ros.encode_pose(1.5, -2.25, 12_000_000_345, frame) == theirs
        assert ros.decode_pose(theirs) == (1.5, -2.25, 12_000_000_345)
    v = t["geometry_msgs/msg/Vector3"]
    twist = t[ros.TWIST](linear=v(x=0.5, y=-1.0, z=0.0), angular=v(x=0.0, y=0.0, z=0.0))
    assert ros.encode_twist(0.5, -1.0) == bytes(store.serialize_cdr(twist, ros.TWIST))


@contextmanager
def started(*args: str) -> Iterator[subprocess.Popen[str]]:
    """``python -m physfield.cli ARGS`` in the background, stopped on the way out."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "physfield.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


def finished(proc: subprocess.Popen[str], timeout: float = 120) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


WORLD = ["--preset", "coverage-30s", "--set", "episode.duration=8", "--seed", "4"]


def test_robots_and_fly_in_lockstep_are_simulate_bit_for_bit(tmp_path: Path) -> None:
    port = free_ports()
    genome = tmp_path / "genome.npy"
    cfg = pf.Config.preset("coverage-30s").with_overrides({"episode.duration": 8.0})
    np.save(genome, np.linspace(-1, 1, pf.genome_size(cfg)))
    endpoint = f"tcp/127.0.0.1:{port}"
    with started("robots", *WORLD, "--listen", endpoint, "--sim-time") as robots:
        assert_loopback(robots)  # listening before fly connects
        fly_args = ["fly", *WORLD, "--genome", str(genome), "--connect", endpoint, "--sim-time"]
        with started(*fly_args, "--out", str(tmp_path / "flown")) as flyer:
            assert_loopback(robots)
            assert_loopback(flyer)
            code, _out, err = finished(flyer)
            assert code == 0, err
        assert finished(robots)[0] == 0
    flown = pf.Episode.load(tmp_path / "flown")
    ep = pf.simulate(cfg, np.load(genome), seed=4)
    bits = np.testing.assert_array_equal
    bits(flown.trajectory.view(np.uint64), ep.trajectory.view(np.uint64))
    bits(flown.visits, ep.visits)
    bits(flown.field_weights.view(np.uint64), ep.field_weights.view(np.uint64))
    assert flown.coverage_m2 == ep.coverage_m2


class FakeTeam:
    """``robots`` robots in this process: poses published at 20 Hz, commands recorded."""

    def __init__(self, endpoint: str, mode: str = "listen", robots: int = 5) -> None:
        ends = {"connect": [], "listen": []}
        ends[mode] = [endpoint]
        self.link = Link("test_team", ends["connect"], ends["listen"])
        self.commands: list[list[tuple[float, float]]] = [[] for _ in range(robots)]
        self.silent: set[int] = set()
        self.pubs = [self.link.publisher(f"/uav{i}/pose", ros.POSE) for i in range(robots)]
        for i in range(robots):
            self.link.subscribe(f"/uav{i}/cmd_vel", ros.TWIST, ros.decode_twist, self._got(i))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._publish, daemon=True)
        self._thread.start()

    def _got(self, i: int):  # type: ignore[no-untyped-def]
        return lambda twist, _: self.commands[i].append(twist)

    def _publish(self) -> None:
        while not self._stop.is_set():
            for i, pub in enumerate(self.pubs):
                if i not in self.silent:
                    pub.put(ros.encode_pose(3.0 + 3 * i, 10.0, time.time_ns()))
            time.sleep(0.05)

    def wait_commands(self, count: int, timeout: float = 30.0) -> None:
        """Until every robot has had ``count`` commands (a slow start under load)."""
        deadline = time.monotonic() + timeout
        while min(len(c) for c in self.commands) < count:
            assert time.monotonic() < deadline, [len(c) for c in self.commands]
            time.sleep(0.02)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.link.close()


@contextmanager
def team(endpoint: str, mode: str = "listen", robots: int = 5) -> Iterator[FakeTeam]:
    t = FakeTeam(endpoint, mode, robots)
    try:
        yield t
    finally:
        t.close()


REALTIME = ["--preset", "coverage-30s", "--set", "controller.kind=coverage-field", "--seed", "1"]


def test_a_real_time_flight_on_the_wall_clock_logs_a_malformed_pose_and_clips() -> None:
    # The one flight on the wall clock; staleness and its lines are timed on a virtual
    # clock (test_team.py), where a busy machine cannot move them.
    endpoint = f"tcp/127.0.0.1:{free_ports()}"
    with team(endpoint) as robots:
        args = ["fly", *REALTIME, "--set", "episode.duration=3", "--connect", endpoint]
        with started(*args) as flyer:
            robots.wait_commands(3)
            robots.pubs[0].put(b"\x00\x01\x00\x00not a pose")
            code, out, err = finished(flyer)
        assert code == 0, err
        assert err.count("malformed geometry_msgs/msg/PoseStamped") == 1
        assert "loop latency" in out
        assert all(c[-1] == (0.0, 0.0) for c in robots.commands)  # zero at the end
        speeds = [np.hypot(*c) for c in robots.commands[1][5:-1]]
        assert max(speeds) > 0.0 and max(speeds) <= 1.0 + 1e-12  # clipped to max_speed


def test_ctrl_c_sends_zero_commands_to_every_robot() -> None:
    endpoint = f"tcp/127.0.0.1:{free_ports()}"
    with team(endpoint) as robots:
        with started("fly", *REALTIME, "--connect", endpoint) as flyer:
            robots.wait_commands(4)
            assert_loopback(flyer)
            flyer.send_signal(signal.SIGINT)
            code, _, err = finished(flyer, 30)
        time.sleep(0.3)
        assert code == 130, err
        assert "sent zero commands to 5 robots" in err
        assert all(c[-1] == (0.0, 0.0) for c in robots.commands)


def test_a_killed_router_stops_the_flight_with_zero_commands() -> None:
    endpoint = f"tcp/127.0.0.1:{free_ports()}"
    router = subprocess.Popen(
        [sys.executable, "-c", ROUTER, endpoint], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        assert_loopback(router)  # type: ignore[arg-type]  # (and listening, before we connect)
        with (
            team(endpoint, "connect") as robots,
            started("fly", *REALTIME, "--connect", endpoint) as flyer,
        ):
            robots.wait_commands(3)
            assert_loopback(router)  # type: ignore[arg-type]
            router.kill()
            code, _, err = finished(flyer, 30)
        assert code == 1, err
        assert "lost the Zenoh router or peer" in err
        assert "sent zero commands to 5 robots" in err
        assert len(err.splitlines()) <= 3, err  # the cause first, one line per event
    finally:
        if router.poll() is None:
            router.kill()
        router.communicate(timeout=30)


def test_no_robot_matched_stops_before_anything_is_sent() -> None:
    endpoint = f"tcp/127.0.0.1:{free_ports()}"
    args = ["fly", *REALTIME, "--listen", endpoint, "--match-timeout", "0.5"]
    with started(*args) as flyer:
        code, _out, err = finished(flyer, 60)
    assert code == 1, err
    assert len(err.splitlines()) == 1, err
    assert "no robot hears its commands after 0.5 s (/uav0/cmd_vel" in err, err


def test_humble_keys_reach_a_humble_subscriber() -> None:
    """A subscriber on Humble's exact key (no type hash) hears fly --distro humble."""
    endpoint = f"tcp/127.0.0.1:{free_ports()}"
    with team(endpoint) as robots:
        key = ros.topic_key(0, "/uav0/cmd_vel", ros.TWIST, distro="humble")
        heard: list[bytes] = []
        sub = robots.link.session.declare_subscriber(key, lambda s: heard.append(s))
        args = ["fly", *REALTIME, "--set", "episode.duration=2", "--connect", endpoint]
        with started(*args, "--distro", "humble") as flyer:
            code, _out, err = finished(flyer)
        sub.undeclare()
    assert code == 0, err
    assert heard and all(s.attachment is not None for s in heard)


ROUTER = """
import json, sys, time, zenoh
conf = zenoh.Config()
conf.insert_json5("mode", '"router"')
conf.insert_json5("scouting/multicast/enabled", "false")
conf.insert_json5("listen/endpoints", json.dumps([sys.argv[1]]))
session = zenoh.open(conf)
time.sleep(600)
"""


def test_bad_topics_endpoints_and_a_missing_extra_are_one_line_errors(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from physfield import cli

    def run(*args: str) -> str:
        monkeypatch.setattr(sys, "argv", ["physfield", *args])
        with pytest.raises(SystemExit) as exit_:
            cli.main()
        assert exit_.value.code != 0
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        return err

    assert "--pose-topic '/uav/pose': must hold {i} once" in run(
        "fly", "--pose-topic", "/uav/pose", "--connect", "tcp/127.0.0.1:7447"
    )
    assert "--cmd-topic '/uav{i}/cmd vel': must give ROS names" in run(
        "robots", "--cmd-topic", "/uav{i}/cmd vel", "--listen", "tcp/127.0.0.1:7447"
    )
    assert "--connect 'tcp/no port': must be a Zenoh endpoint" in run(
        "fly", "--connect", "tcp/no port"
    )
    monkeypatch.setitem(cli.options.EXTRA_MODULES, "ros", "physfield_no_such_module")
    assert "pip install 'physfield[ros]'" in run("fly", "--connect", "tcp/127.0.0.1:7447")


def test_a_pilot_knows_its_episodes_map() -> None:
    from physfield import _core
    from physfield.episode import parse_obstacles

    cfg = pf.Config.preset("maps-30s").with_overrides({"episode.duration": 1.0})
    pilot = _core.Pilot(cfg.core(), None, 7)
    assert parse_obstacles(pilot.obstacles()) == pf.simulate(cfg, None, 7).obstacles
    assert len(parse_obstacles(pilot.obstacles())) >= 1
