"""A Zenoh session speaking rmw_zenoh's wire format (the ``ros`` extra) as a distro's
rmw_zenoh writes it: a ROS 2 node's liveliness token, publishers that attach sequence
number, timestamp and GID (the hash of their token, as rmw_zenoh derives it) to every
sample, and subscriptions that match any type hash. ``fly`` and ``robots`` both use it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from physfield.robots import ros

__all__ = ["Link", "LinkOptions", "Publisher", "wait_matched"]


@dataclass(frozen=True)
class LinkOptions:
    """How ``fly`` and ``robots`` reach a team over Zenoh, and keep time with it: the
    session's endpoints (listening makes a peer, only connecting a client), the ROS domain,
    the topic templates (``{i}``: the robot), lockstep (poses carry simulated time and every
    step waits for every robot) and how old a pose or command may be before it is stale."""

    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    scout: bool = False
    domain: int = 0
    pose_topic: str = "/uav{i}/pose"
    cmd_topic: str = "/uav{i}/cmd_vel"
    lockstep: bool = False
    stale_after: float = 0.5
    #: Whose rmw_zenoh keys and tokens to write: ``humble``, ``jazzy`` or ``rolling``.
    distro: str = "jazzy"
    #: Seconds to wait for the other side's subscriptions before giving up.
    match_timeout: float = 10.0

    def topics(self, robots: int) -> tuple[list[str], list[str]]:
        """Every robot's pose topic and command topic, checked (one-line errors)."""
        return (
            ros.topic_names(self.pose_topic, robots, "pose_topic"),
            ros.topic_names(self.cmd_topic, robots, "cmd_topic"),
        )

    def open(self, node: str) -> Link:
        """A session as the ROS 2 node ``node``, its endpoints checked first."""
        connect = ros.endpoints(self.connect, "connect")
        listen = ros.endpoints(self.listen, "listen")
        return Link(node, connect, listen, self.scout, self.domain, self.distro)


class Publisher:
    """One topic's publisher: CDR payloads out, each with rmw_zenoh's attachment."""

    def __init__(self, session: Any, key: str, gid: bytes) -> None:
        self._publisher = session.declare_publisher(key)
        self._gid = gid
        self._sequence = 0
        self.key = key

    def put(self, payload: bytes) -> None:
        self._sequence += 1
        attachment = ros.Attachment(self._sequence, time.time_ns(), self._gid).encode()
        self._publisher.put(payload, attachment=attachment)

    @property
    def matched(self) -> bool:
        return bool(self._publisher.matching_status.matching)


def wait_matched(publishers: list[Publisher], timeout: float) -> bool:
    """Waits until every publisher has a matching subscriber (a sample sent before is
    lost), for ``timeout`` seconds at most; whether they all have."""
    deadline = time.monotonic() + timeout
    while not all(p.matched for p in publishers):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.005)
    return True


class Link:
    """A Zenoh session as one ROS 2 node named ``node``, on ``domain``."""

    def __init__(
        self,
        node: str,
        connect: list[str],
        listen: list[str],
        scout: bool = False,
        domain: int = 0,
        distro: str = "jazzy",
    ) -> None:
        import zenoh

        # Listening makes a peer; only connecting, a client, whose every sample goes
        # through the router or peer it connects to, so losing that one is noticed.
        mode = "peer" if listen or scout else "client"
        try:
            self.session = zenoh.open(ros.session_config(connect, listen, scout, mode))
        except zenoh.ZError as err:
            where = ", ".join(connect + listen) or "no endpoint"
            raise ConnectionError(f"cannot open a Zenoh session on {where}: {err}") from None
        self.domain, self.node, self.distro = domain, node, distro
        self.id = str(self.session.info.zid())
        self._entities = 0
        self._tokens = [
            self.session.liveliness().declare_token(ros.node_token(domain, self.id, 0, node))
        ]
        self._subscribers: list[Any] = []

    def _token(self, kind: str, topic: str, ros_type: str) -> str:
        self._entities += 1
        key = ros.entity_token(
            self.domain,
            self.id,
            0,
            self._entities,
            kind,
            self.node,
            topic,
            ros_type,
            distro=self.distro,
        )
        self._tokens.append(self.session.liveliness().declare_token(key))
        return key

    def publisher(self, topic: str, ros_type: str) -> Publisher:
        token = self._token("MP", topic, ros_type)
        key = ros.topic_key(self.domain, topic, ros_type, distro=self.distro)
        return Publisher(self.session, key, ros.gid(token))

    def subscribe(
        self,
        topic: str,
        ros_type: str,
        decode: Callable[[bytes], Any],
        on_message: Callable[[Any, float], None],
    ) -> None:
        """Calls ``on_message(decoded, received_at)`` for every well-formed sample on
        ``topic`` (any type hash); a malformed one is dropped, and logged on one line the
        first time each publisher sends one."""
        self._token("MS", topic, ros_type)
        key = ros.topic_key(self.domain, topic, ros_type, "*")
        logged: set[bytes] = set()

        def handle(sample: Any) -> None:
            received = time.monotonic()
            try:
                message = decode(sample.payload.to_bytes())
            except ValueError as err:
                attachment = sample.attachment
                publisher = attachment.to_bytes()[17:] if attachment is not None else b""
                if publisher not in logged:
                    logged.add(publisher)
                    line = f"physfield: {topic}: {err}; dropped (logged once per publisher)"
                    print(line, file=sys.stderr, flush=True)
                return
            on_message(message, received)

        self._subscribers.append(self.session.declare_subscriber(key, handle))

    def connected(self) -> bool:
        """Whether the session reaches a router or a peer."""
        info = self.session.info
        return bool(list(info.routers_zid()) or list(info.peers_zid()))

    def close(self) -> None:
        for token in self._tokens:
            token.undeclare()
        self.session.close()
