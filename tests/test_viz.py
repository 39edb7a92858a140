"""Foxglove (docs/robots.md): an episode exported as MCAP and read back with the ``mcap``
reader (channels, schemas, counts, positions decoded to the trajectory), written
atomically; and the live WebSocket on 127.0.0.1, through the Foxglove handshake to a
subscribed message."""

from __future__ import annotations

import asyncio
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf

pytest.importorskip("foxglove")
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from loopback import assert_loopback
from mcap.reader import make_reader

from physfield import viz

ROOT = Path(__file__).resolve().parents[1]


def episode() -> pf.Episode:
    cfg = pf.Config.preset("maps-failures").with_overrides(
        {"episode.duration": 30.0, "agents.failure_window": [5.0, 25.0]}
    )
    return pf.simulate(cfg, np.linspace(-1, 1, pf.genome_size(cfg)), seed=3)


def decoder(schema):  # type: ignore[no-untyped-def]
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def test_an_exported_episode_reads_back_as_the_episode(tmp_path: Path) -> None:
    ep = episode()
    path = viz.export_mcap(ep, tmp_path / "ep.mcap")
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        channels = {c.topic: c for c in summary.channels.values()}
        schemas = {t: summary.schemas[c.schema_id].name for t, c in channels.items()}
        assert schemas == {
            "/scene": "foxglove.SceneUpdate",
            "/agents": "foxglove.PosesInFrame",
            "/field": "foxglove.Grid",
            "/coverage": "foxglove.Grid",
            "/failures": "foxglove.Log",
            "/metrics": "physfield.Metrics",
        }
        counts = {t: summary.statistics.channel_message_counts[c.id] for t, c in channels.items()}
        failed = int(np.isfinite(ep.failure_times).sum())
        assert failed >= 1
        assert counts["/agents"] == counts["/metrics"] == len(ep.times)
        assert counts["/field"] == len(ep.field_times)
        assert counts["/failures"] == failed and counts["/coverage"] == 1
        poses = decoder(summary.schemas[channels["/agents"].schema_id])
        rows = []
        for _, _, message in reader.iter_messages(topics=["/agents"]):
            msg = poses.FromString(message.data)
            rows.append([(p.position.x, p.position.y) for p in msg.poses])
            assert msg.frame_id == "map"
        metrics = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/metrics"])]
    for k, row in enumerate(rows):
        working = np.isfinite(ep.trajectory[k]).all(axis=1)
        np.testing.assert_array_equal(np.array(row).reshape(-1, 2), ep.trajectory[k][working])
    assert [m["coverage_m2"] for m in metrics] == list(ep.coverage_curve)
    assert metrics[-1]["working"] == ep.config.agents.count - failed


def test_a_failed_export_leaves_the_file_that_was_there(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ep = episode()
    path = tmp_path / "ep.mcap"
    path.write_bytes(b"kept")

    def broken(*_: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(viz, "log_episode", broken)
    with pytest.raises(RuntimeError):
        viz.export_mcap(ep, path)
    assert path.read_bytes() == b"kept"
    assert [p.name for p in tmp_path.iterdir()] == ["ep.mcap"]


def test_export_mcap_from_the_command_line(tmp_path: Path) -> None:
    episode().save(tmp_path / "run" / "episode.npz")
    out = tmp_path / "ep.mcap"
    cmd = [sys.executable, "-m", "physfield.cli", "export", "--mcap", "--out", str(out)]
    done = subprocess.run([*cmd, str(tmp_path / "run")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 10_000
    bad = subprocess.run([*cmd, str(out)], capture_output=True, text=True)
    assert bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_the_live_server_completes_the_foxglove_handshake_on_loopback(tmp_path: Path) -> None:
    websockets = pytest.importorskip("websockets")
    cmd = [sys.executable, "-m", "physfield.cli", "simulate", "--preset", "paper"]
    cmd += ["--set", "episode.duration=3", "--out", str(tmp_path), "--live", "--live-port", "0"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        line = ""
        while "live:" not in line:
            line = proc.stderr.readline()
            assert line, "the server never started"
        port = int(re.search(r"127\.0\.0\.1:(\d+)", line).group(1))  # type: ignore[union-attr]
        assert_loopback(proc)  # type: ignore[arg-type]

        async def talk() -> bytes:
            url = f"ws://127.0.0.1:{port}"
            async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
                assert json.loads(await ws.recv())["op"] == "serverInfo"
                channels: dict[str, int] = {}
                while "/agents" not in channels:
                    message = json.loads(await asyncio.wait_for(ws.recv(), 10))
                    if message["op"] == "advertise":
                        channels |= {c["topic"]: c["id"] for c in message["channels"]}
                subscribe = {"id": 7, "channelId": channels["/agents"]}
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscribe]}))
                while True:
                    data = await asyncio.wait_for(ws.recv(), 10)
                    if isinstance(data, bytes):
                        return data

        data = asyncio.run(talk())
        # A message-data frame (opcode 1) for subscription 7.
        assert data[0] == 1 and int.from_bytes(data[1:5], "little") == 7
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_the_live_server_takes_a_flights_field_and_coverage() -> None:
    from physfield import _core

    cfg = pf.Config.preset("paper-30s")
    pilot = _core.Pilot(cfg.core(), np.zeros(pf.genome_size(cfg)), 3)
    pilot.decide()
    visits, m2, fraction = pilot.coverage()
    server = viz.LiveServer(cfg, port=0)
    try:
        server.grids(0.0, pilot.generators, pilot.field_weights(), visits, (m2, fraction))
        server.grids(1.0, pilot.generators, None, visits, (m2, fraction))  # no field: coverage
    finally:
        server.stop()
