"""The sockets of the servers tests start: free ports for them, and which addresses a
process's sockets are bound to (every server listens on 127.0.0.1 only)."""

from __future__ import annotations

import os
import random
import socket
import subprocess
import time
from pathlib import Path


def free_ports(count: int = 1) -> int:
    """A first port with ``count`` ports from it free on 127.0.0.1 for TCP and UDP (each
    checked), drawn below the kernel's ephemeral range: no socket bound to port 0 (this
    process's, a server's, another program's on a shared machine) can take one of them
    between this check and the server's own bind. Drawn afresh, never seeded: suites
    running side by side draw different ports."""
    low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    draw = random.SystemRandom()
    for _ in range(200):
        first = draw.randrange(10_000, low - count)
        if all(_free(port) for port in range(first, first + count)):
            return first
    raise RuntimeError(f"no {count} free ports in a row below {low}")


def _free(port: int) -> bool:
    for kind in (socket.SOCK_STREAM, socket.SOCK_DGRAM):
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


def local_addresses(pid: int) -> set[str]:
    """The local addresses of every TCP and UDP socket process ``pid`` holds."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = set()
    for table in ("tcp", "tcp6", "udp", "udp6"):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                found.add(fields[1].split(":")[0])
    return found


LOOPBACK = {"0100007F", "00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}


def assert_loopback(proc: subprocess.Popen[str]) -> None:
    """Waits (up to 10 s) for ``proc`` to open its sockets, then checks each is loopback."""
    addresses: set[str] = set()
    deadline = time.monotonic() + 10
    while not addresses and proc.poll() is None and time.monotonic() < deadline:
        addresses = local_addresses(proc.pid)
        time.sleep(0.02)
    assert addresses and addresses <= LOOPBACK, addresses
