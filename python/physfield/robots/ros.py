"""ROS 2 over Zenoh with no ROS install (the ``ros`` extra): rmw_zenoh's wire format
(docs/robots.md), as its design document gives it.

- A topic's data travels on the key ``<domain>/<topic>/<DDS type name>/<type hash>``, for
  example ``0/uav1/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_<hex>``; the hash is
  ROS 2's RIHS01 type hash on Jazzy and Rolling, and ``TypeHashNotSupported`` on Humble,
  which has no type hashes (``distro``). Subscribers match any hash (``*``).
- Payloads are CDR, little-endian, with the header ``00 01 00 00`` (``rosbags``); decoders
  take either byte order, any encapsulation options and trailing padding.
- Every sample carries a 33-byte attachment: the publisher's sequence number (int64 LE,
  rising by one per sample), the source timestamp (int64 LE, ns since the UNIX epoch), and
  the publisher's 16-byte GID after its length (one byte, 16). rmw_zenoh derives the GID
  from the entity's liveliness token: the XXH3-128 hash of the token key, its low 64 bits
  then its high 64 bits, little-endian (``gid``).
- Liveliness tokens make a node and its publishers and subscriptions visible to the ROS
  graph (``ros2 topic list``): ``@ros2_lv/<domain>/<session id>/<node id>/<entity id>/<kind>/
  <enclave>/<namespace>/<node>[/<topic>/<type>/<hash>/<qos>]``, names mangled (``/`` → ``%``).
"""

from __future__ import annotations

import functools
import json
import re
import struct
from dataclasses import dataclass
from typing import Any

from physfield.errors import ArgumentError

__all__ = [
    "ATTACHMENT_SIZE",
    "DISTROS",
    "POSE",
    "TWIST",
    "Attachment",
    "dds_type_name",
    "decode_pose",
    "decode_twist",
    "encode_pose",
    "encode_twist",
    "endpoints",
    "entity_token",
    "gid",
    "mangle",
    "node_token",
    "session_config",
    "topic_key",
    "topic_names",
    "type_hash",
]

#: The ROS 2 distributions whose rmw_zenoh keys and tokens are written (``--distro``).
DISTROS = ("humble", "jazzy", "rolling")
#: What Humble's rmw_zenoh writes where later distros write the type hash.
NO_TYPE_HASH = "TypeHashNotSupported"
POSE = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/Twist"
ATTACHMENT_SIZE = 33
#: The compact QoS rmw_zenoh writes for the defaults with a depth of 10 (its
#: ``qos_to_keyexpr``): reliability, durability, history and depth, deadline, lifespan,
#: liveliness.
DEFAULT_QOS = "::,10:,:,:,,"

_NAME = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
_ENDPOINT = re.compile(r"^(tcp|udp)/(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.\-]+):([0-9]{1,5})$")


@functools.cache
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def dds_type_name(ros_type: str) -> str:
    """``geometry_msgs/msg/Twist`` → ``geometry_msgs::msg::dds_::Twist_``."""
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def type_hash(ros_type: str, distro: str = "jazzy") -> str:
    """The type hash ``distro``'s rmw_zenoh writes for ``ros_type``: RIHS01 of Jazzy's
    definitions (Rolling's are the same for these messages), none on Humble."""
    if distro == "humble":
        return NO_TYPE_HASH
    return str(_typestore().hash_rihs01(ros_type))


def topic_key(
    domain: int, topic: str, ros_type: str, hash_: str | None = None, distro: str = "jazzy"
) -> str:
    """The key a topic's samples travel on; ``hash_="*"`` to match any type hash."""
    hash_ = hash_ or type_hash(ros_type, distro)
    return f"{domain}/{topic.strip('/')}/{dds_type_name(ros_type)}/{hash_}"


def gid(token_key: str) -> bytes:
    """The GID rmw_zenoh gives the entity of liveliness token ``token_key``: XXH3-128 of
    the key, low 64 bits then high, each little-endian (``Entity`` in its
    ``liveliness_utils.cpp``)."""
    import xxhash

    value = xxhash.xxh3_128_intdigest(token_key.encode())
    return (value & (2**64 - 1)).to_bytes(8, "little") + (value >> 64).to_bytes(8, "little")


def mangle(name: str) -> str:
    """A name in a liveliness token: each ``/`` replaced by ``%`` (``%`` alone if empty)."""
    return name.replace("/", "%") or "%"


def node_token(domain: int, session: str, node_id: int, node: str, namespace: str = "") -> str:
    """The liveliness token of a node."""
    ns = mangle(namespace)
    return f"@ros2_lv/{domain}/{session}/{node_id}/{node_id}/NN/%/{ns}/{node}"


def entity_token(
    domain: int,
    session: str,
    node_id: int,
    entity_id: int,
    kind: str,
    node: str,
    topic: str,
    ros_type: str,
    qos: str = DEFAULT_QOS,
    namespace: str = "",
    distro: str = "jazzy",
) -> str:
    """The liveliness token of a publisher (``kind="MP"``) or subscription (``"MS"``)."""
    name = "/" + topic.strip("/")
    return (
        f"@ros2_lv/{domain}/{session}/{node_id}/{entity_id}/{kind}/%/{mangle(namespace)}/{node}/"
        f"{mangle(name)}/{dds_type_name(ros_type)}/{type_hash(ros_type, distro)}/{qos}"
    )


@dataclass(frozen=True)
class Attachment:
    """What rmw_zenoh attaches to every sample."""

    sequence: int
    timestamp_ns: int
    gid: bytes

    def encode(self) -> bytes:
        if len(self.gid) != 16:
            raise ValueError(f"a GID has 16 bytes, got {len(self.gid)}")
        return struct.pack("<qqB", self.sequence, self.timestamp_ns, 16) + self.gid

    @classmethod
    def decode(cls, data: bytes) -> Attachment:
        if len(data) != ATTACHMENT_SIZE or data[16] != 16:
            raise ValueError(f"an attachment has {ATTACHMENT_SIZE} bytes, got {len(data)}")
        sequence, stamp = struct.unpack_from("<qq", data)
        return cls(sequence, stamp, bytes(data[17:]))


def _stamp(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


# CDR, little-endian (the encapsulation header 00 01 00 00), laid out by hand for the two
# messages: rosbags' general codec costs tens of µs a message, too much for hundreds of
# robots at 10 Hz (tests check the bytes against rosbags').
_CDR_LE = b"\x00\x01\x00\x00"
_TWIST = struct.Struct("<6d")
_POSE = struct.Struct("<7d")  # position x, y, z, orientation x, y, z, w


def encode_pose(x: float, y: float, stamp_ns: int, frame: str = "map") -> bytes:
    """A ``PoseStamped`` at (x, y, 0), unrotated, in CDR."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    name = frame.encode() + b"\x00"
    head = struct.pack("<iII", sec, nanosec, len(name)) + name
    pad = b"\x00" * (-len(head) % 8)  # the pose's float64s align to 8 in the body
    return _CDR_LE + head + pad + _POSE.pack(float(x), float(y), 0.0, 0.0, 0.0, 0.0, 1.0)


def _byte_order(data: bytes) -> str:
    """The struct byte order of a plain-CDR payload from its encapsulation header (``00 00``
    big-endian, ``00 01`` little-endian; the two option bytes after it are ignored)."""
    if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError("not plain CDR")
    return "<" if data[1] == 1 else ">"


def decode_pose(data: bytes) -> tuple[float, float, int]:
    """(x, y, stamp in ns) of a ``PoseStamped`` in CDR of either byte order, with any
    encapsulation options and trailing padding; ``ValueError`` if it cannot be one."""
    try:
        order = _byte_order(data)
        sec, nanosec, length = struct.unpack_from(order + "iII", data, 4)
        if length == 0 or length > 4096 or data[16 + length - 1] != 0:
            raise ValueError("bad frame_id")
        start = 16 + length
        start += -(start - 4) % 8
        x, y, *_ = struct.unpack_from(order + "7d", data, start)
        return x, y, sec * 1_000_000_000 + nanosec
    except (struct.error, IndexError, ValueError) as err:
        raise ValueError(f"malformed {POSE} ({err})") from None


def encode_twist(vx: float, vy: float) -> bytes:
    """A ``Twist`` of linear (vx, vy, 0) and no rotation, in CDR."""
    return _CDR_LE + _TWIST.pack(float(vx), float(vy), 0.0, 0.0, 0.0, 0.0)


def decode_twist(data: bytes) -> tuple[float, float]:
    """(vx, vy) of a ``Twist`` in CDR of either byte order, with any encapsulation options
    and trailing padding; ``ValueError`` if it cannot be one."""
    try:
        vx, vy, *_ = struct.unpack_from(_byte_order(data) + "6d", data, 4)
    except (struct.error, ValueError) as err:
        raise ValueError(f"malformed {TWIST} ({len(data)} bytes: {err})") from None
    return vx, vy


def topic_names(template: str, agents: int, option: str) -> list[str]:
    """One topic per agent from a template holding ``{i}`` (say ``/uav{i}/pose``), each a
    valid ROS name; else a one-line ``ArgumentError`` naming ``option``."""
    if template.count("{i}") != 1:
        raise ArgumentError(option, repr(template), "must hold {i} once, e.g. /uav{i}/pose")
    names = [template.replace("{i}", str(i)) for i in range(agents)]
    if not _NAME.match(names[0]):
        raise ArgumentError(option, repr(template), "must give ROS names: letters, digits, _ and /")
    return names


def endpoints(values: tuple[str, ...] | list[str], option: str) -> list[str]:
    """Zenoh endpoints such as ``tcp/127.0.0.1:7447``, checked."""
    for v in values:
        m = _ENDPOINT.match(v)
        if not m or not 0 < int(m.group(3)) < 65536:
            raise ArgumentError(option, repr(v), "must be a Zenoh endpoint such as tcp/HOST:PORT")
    return list(values)


def session_config(
    connect: list[str], listen: list[str], scout: bool = False, mode: str = "peer"
) -> Any:
    """A Zenoh session's config: ``mode`` (``peer``, ``client`` or ``router``), the
    endpoints, multicast scouting off unless ``scout``."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(scout))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    return conf
