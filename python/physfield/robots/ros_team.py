"""Robots behind ROS 2 topics over Zenoh, in rmw_zenoh's wire format (the ``ros`` extra):
``Team``'s first implementation. Each robot publishes a ``geometry_msgs/msg/PoseStamped``
and obeys a ``geometry_msgs/msg/Twist``."""

from __future__ import annotations

import numpy as np

from physfield.robots import ros
from physfield.robots.link import Link, LinkOptions, wait_matched
from physfield.robots.team import Mailbox

__all__ = ["RosTeam"]


class RosTeam:
    """``robots`` robots on the topics of ``options``, reached by one node's session."""

    def __init__(self, options: LinkOptions, robots: int, physics_dt: float, node: str) -> None:
        pose_topics, cmd_topics = options.topics(robots)
        # In lockstep the loop waits on every pose and keeps each by its step; in real time
        # it polls the latest.
        lockstep = self._lockstep = options.lockstep
        self._poses = Mailbox(robots, "pose", physics_dt if lockstep else None, notify=lockstep)
        self._link: Link = options.open(node)
        self._pose_topics, self._cmd_topics = pose_topics, cmd_topics
        try:
            for i, topic in enumerate(pose_topics):
                self._link.subscribe(topic, ros.POSE, ros.decode_pose, self._poses.receiver(i))
            self._publishers = [self._link.publisher(t, ros.TWIST) for t in cmd_topics]
        except BaseException:
            self._link.close()
            raise

    @property
    def robots(self) -> int:
        return len(self._pose_topics)

    @property
    def lockstep(self) -> bool:
        return self._lockstep

    @property
    def poses(self) -> Mailbox:
        return self._poses

    @property
    def lost(self) -> str:
        return "lost the Zenoh router or peer"

    def channels(self, robot: int) -> tuple[str, str]:
        return self._pose_topics[robot], self._cmd_topics[robot]

    def send(self, commands: np.ndarray) -> None:
        for publisher, (vx, vy) in zip(self._publishers, commands, strict=True):
            publisher.put(ros.encode_twist(vx, vy))

    def unmatched(self, timeout: float) -> list[int]:
        wait_matched(self._publishers, timeout)
        return [i for i, publisher in enumerate(self._publishers) if not publisher.matched]

    def connected(self) -> bool:
        return self._link.connected()

    def close(self) -> None:
        self._link.close()
