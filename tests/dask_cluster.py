"""A real Dask cluster for tests: `dask scheduler` and `dask worker` processes, every
socket on 127.0.0.1 (dashboards included), stopped when the test ends, even on failure."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path


def _command(name: str) -> list[str]:
    """The `dask` console script of this interpreter's environment."""
    script = Path(sys.executable).with_name("dask")
    return [str(script) if script.exists() else shutil.which("dask") or "dask", name]


class DaskCluster:
    """One scheduler and ``workers`` single-thread workers (no nanny, so SIGKILL of a
    worker is a worker lost for good), logs under ``root``."""

    def __init__(self, root: Path, workers: int = 2) -> None:
        self.root = root
        self.root.mkdir(parents=True, exist_ok=True)
        self.workers: list[subprocess.Popen[bytes]] = []
        self.scheduler: subprocess.Popen[bytes] | None = None
        try:
            self._start(workers)
        except BaseException:
            self.stop()
            raise

    def _spawn(self, args: list[str], log: str) -> subprocess.Popen[bytes]:
        env = {**os.environ, "RAYON_NUM_THREADS": "1"}
        with open(self.root / log, "wb") as out:
            return subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=env)

    def _start(self, workers: int) -> None:
        file = self.root / "scheduler.json"
        self.scheduler = self._spawn(
            [
                *_command("scheduler"),
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--dashboard-address",
                "127.0.0.1:0",
                "--scheduler-file",
                str(file),
            ],
            "scheduler.log",
        )
        deadline = time.monotonic() + 30
        while not file.exists() or not file.read_text().strip():
            if time.monotonic() > deadline or self.scheduler.poll() is not None:
                raise RuntimeError(f"the scheduler did not start: {self.log('scheduler.log')}")
            time.sleep(0.05)
        self.address = json.loads(file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:"), self.address
        for i in range(workers):
            self.add_worker(f"worker-{i}")
        self.wait_for_workers(workers)
        self.check_loopback_only()

    def check_loopback_only(self) -> None:
        """Every socket the cluster listens on is bound to 127.0.0.1, dashboards included."""
        import psutil

        for proc in [self.scheduler, *self.workers]:
            assert proc is not None
            for conn in psutil.Process(proc.pid).net_connections(kind="inet"):
                if conn.status == psutil.CONN_LISTEN:
                    assert conn.laddr.ip == "127.0.0.1", f"pid {proc.pid} listens on {conn.laddr}"

    def add_worker(self, name: str) -> subprocess.Popen[bytes]:
        proc = self._spawn(
            [
                *_command("worker"),
                self.address,
                "--host",
                "127.0.0.1",
                "--dashboard-address",
                "127.0.0.1:0",
                "--nthreads",
                "1",
                "--no-nanny",
                "--name",
                name,
                "--local-directory",
                str(self.root / name),
            ],
            f"{name}.log",
        )
        self.workers.append(proc)
        return proc

    def wait_for_workers(self, count: int, timeout: float = 60.0) -> None:
        from distributed import Client

        with Client(self.address, set_as_default=False, timeout=30) as client:
            client.wait_for_workers(count, timeout=timeout)

    def log(self, name: str) -> str:
        path = self.root / name
        return path.read_text(errors="replace")[-2000:] if path.exists() else ""

    def kill_worker(self, i: int) -> None:
        self.workers[i].send_signal(signal.SIGKILL)
        self.workers[i].wait(timeout=10)

    def kill_scheduler(self) -> None:
        assert self.scheduler is not None
        self.scheduler.send_signal(signal.SIGKILL)
        self.scheduler.wait(timeout=10)

    def stop(self) -> None:
        """Workers first, then the scheduler; SIGTERM, and SIGKILL after 5 s."""
        for group in (self.workers, [p for p in [self.scheduler] if p is not None]):
            for proc in group:
                if proc.poll() is None:
                    proc.terminate()
            for proc in group:
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(timeout=10)
