"""Which addresses a process's sockets are bound to: tests check that every server they
start listens on 127.0.0.1 only."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path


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
