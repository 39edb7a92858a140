"""rmw_zenoh's wire format per distro, without a network: keys, tokens, GIDs, type hashes
and tolerant CDR decoding. The golden values were confirmed independently: the RIHS01
hashes by rosidl's algorithm written out here (not rosbags'), the GIDs by compiling
rmw_zenoh's own ``simplified_xxhash3.cpp`` (rolling) and hashing the same keys."""

from __future__ import annotations

import hashlib
import json
import struct

import pytest

pytest.importorskip("rosbags")
pytest.importorskip("xxhash")

from physfield.robots import ros

TWIST_HASH = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
POSE_HASH = "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"

# rosidl's calculate_type_hash: the type description (names and field types only) and
# its referenced types sorted by name, as compact JSON, SHA-256.
_DOUBLE, _NESTED, _INT32, _UINT32, _STRING = 11, 1, 6, 7, 17
_TYPES = {
    "geometry_msgs/msg/Vector3": [("x", _DOUBLE), ("y", _DOUBLE), ("z", _DOUBLE)],
    "geometry_msgs/msg/Twist": [
        ("linear", "geometry_msgs/msg/Vector3"),
        ("angular", "geometry_msgs/msg/Vector3"),
    ],
    "geometry_msgs/msg/Point": [("x", _DOUBLE), ("y", _DOUBLE), ("z", _DOUBLE)],
    "geometry_msgs/msg/Quaternion": [
        ("x", _DOUBLE),
        ("y", _DOUBLE),
        ("z", _DOUBLE),
        ("w", _DOUBLE),
    ],
    "geometry_msgs/msg/Pose": [
        ("position", "geometry_msgs/msg/Point"),
        ("orientation", "geometry_msgs/msg/Quaternion"),
    ],
    "builtin_interfaces/msg/Time": [("sec", _INT32), ("nanosec", _UINT32)],
    "std_msgs/msg/Header": [("stamp", "builtin_interfaces/msg/Time"), ("frame_id", _STRING)],
    "geometry_msgs/msg/PoseStamped": [
        ("header", "std_msgs/msg/Header"),
        ("pose", "geometry_msgs/msg/Pose"),
    ],
}


def _fields(name: str) -> list[dict[str, object]]:
    out = []
    for field, kind in _TYPES[name]:
        nested = kind if isinstance(kind, str) else ""
        type_id = _NESTED if nested else kind
        out.append(
            {
                "name": field,
                "type": {
                    "type_id": type_id,
                    "capacity": 0,
                    "string_capacity": 0,
                    "nested_type_name": nested,
                },
            }
        )
    return out


def _referenced(name: str, seen: set[str]) -> set[str]:
    for _, kind in _TYPES[name]:
        if isinstance(kind, str) and kind not in seen:
            seen.add(kind)
            _referenced(kind, seen)
    return seen


def rosidl_type_hash(name: str) -> str:
    description = {
        "type_description": {"type_name": name, "fields": _fields(name)},
        "referenced_type_descriptions": [
            {"type_name": r, "fields": _fields(r)} for r in sorted(_referenced(name, set()))
        ],
    }
    text = json.dumps(description, ensure_ascii=True, indent=None, separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()


def test_the_type_hashes_are_rosidls() -> None:
    assert rosidl_type_hash(ros.TWIST) == ros.type_hash(ros.TWIST) == TWIST_HASH
    assert rosidl_type_hash(ros.POSE) == ros.type_hash(ros.POSE) == POSE_HASH
    assert ros.type_hash(ros.TWIST, "rolling") == TWIST_HASH


def test_keys_and_tokens_per_distro() -> None:
    twist = "geometry_msgs::msg::dds_::Twist_"
    assert ros.topic_key(0, "/uav1/cmd_vel", ros.TWIST) == f"0/uav1/cmd_vel/{twist}/{TWIST_HASH}"
    humble = ros.topic_key(3, "/uav1/cmd_vel", ros.TWIST, distro="humble")
    assert humble == f"3/uav1/cmd_vel/{twist}/TypeHashNotSupported"
    token = ros.entity_token(0, "ab12", 0, 4, "MP", "physfield_fly", "/uav1/cmd_vel", ros.TWIST)
    assert token == (
        f"@ros2_lv/0/ab12/0/4/MP/%/%/physfield_fly/%uav1%cmd_vel/{twist}/{TWIST_HASH}/::,10:,:,:,,"
    )
    humble_token = ros.entity_token(
        0, "ab12", 0, 4, "MP", "physfield_fly", "/uav1/cmd_vel", ros.TWIST, distro="humble"
    )
    assert humble_token == token.replace(TWIST_HASH, "TypeHashNotSupported")


# Keys of 1, 26, 200 and 258 bytes (each of XXH3's length paths), and the GIDs that
# rmw_zenoh's simplified_xxhash3.cpp gives them.
GOLDEN_GIDS = {
    "a": "1f4e961eb632c6e63468f15a70af6fa9",
    "@ros2_lv/0/ab/0/0/NN/%/%/n": "cda764bb82f18858339ba9ea9152102c",
    "@ros2_lv/0/1f2e3d4c5b6a79880123456789abcdef/0/1/MP/%/%/physfield_fly/%uav0%cmd_vel/"
    f"geometry_msgs::msg::dds_::Twist_/{TWIST_HASH}/::,10:,:,:,,": (
        "51c28e4c872688951c0114252b3f05cb"
    ),
    "@ros2_lv/0/1f2e3d4c5b6a79880123456789abcdef/0/2/MS/%/%/physfield_robots_with_a_long_name/"
    "%robot_number_three_hundred_and_nineteen%pose/geometry_msgs::msg::dds_::PoseStamped_/"
    f"{POSE_HASH}/::,10:,:,:,,": "cc0275dc613a0f868010d056283d85f8",
}


@pytest.mark.parametrize("key", GOLDEN_GIDS)
def test_a_gid_is_rmw_zenohs_hash_of_the_token(key: str) -> None:
    assert ros.gid(key).hex() == GOLDEN_GIDS[key]


def test_padded_big_endian_and_optioned_cdr_decodes() -> None:
    twist = ros.encode_twist(0.5, -1.0)
    assert ros.decode_twist(twist + b"\x00" * 4) == (0.5, -1.0)  # trailing padding
    assert ros.decode_twist(b"\x00\x01\x00\x03" + twist[4:]) == (0.5, -1.0)  # options
    big = b"\x00\x00\x00\x00" + struct.pack(">6d", 0.5, -1.0, 0, 0, 0, 0)
    assert ros.decode_twist(big) == (0.5, -1.0)
    pose = ros.encode_pose(1.5, -2.25, 12_000_000_345)
    assert ros.decode_pose(pose + b"\x00" * 8) == (1.5, -2.25, 12_000_000_345)
    # What cannot be one is refused.
    for bad in (twist[:40], b"\x00\x07\x00\x00" + twist[4:], b"", pose[:30]):
        with pytest.raises(ValueError, match="malformed"):
            (ros.decode_twist if len(bad) != 30 else ros.decode_pose)(bad)
