"""The robot transports that ``fly`` and ``robots`` offer, in one table: each one's own
command-line options, the options object they make, the extra it needs, the team ``fly``
flies and the stand-in ``robots`` plays. Adding a transport is its module (a ``Team`` and a
stand-in), its row here and its docs: the verbs read nothing else."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import click
import numpy as np

from physfield.config import Config

__all__ = ["OPTIONS", "TRANSPORTS", "Transport", "chosen"]

Decorator = Callable[[Callable[..., Any]], Callable[..., Any]]


@dataclass(frozen=True)
class Transport:
    """One way to reach robots."""

    #: As the docs and errors name it.
    name: str
    #: The optional extra its module needs (``pip install physfield[EXTRA]``).
    extra: str
    #: Those of its options that only it reads: given with another transport, refused.
    marks: tuple[str, ...]
    #: Whether the verb's option values choose it (the last row: when no other does).
    picks: Callable[[dict[str, Any]], bool]
    #: Its options object from the verb's values (each option refused by name).
    read: Callable[[dict[str, Any]], Any]
    #: The team ``fly`` flies: (options, config, arm).
    team: Callable[[Any, Config, bool], Any]
    #: The stand-in ``robots`` plays: (config, seed, options, log) → trajectory.
    play: Callable[[Config, int, Any, Callable[[str], None]], np.ndarray]

    @property
    def keys(self) -> tuple[str, ...]:
        """The keys of its own options."""
        return tuple(key for name, key, _ in OPTIONS if name == self.name)


#: Every transport's options, in the order the help shows them: the transport that reads
#: it (``None``: every one), the key the verb gets, and the option.
OPTIONS: tuple[tuple[str | None, str, Decorator], ...] = (
    (
        None,
        "stale_after",
        click.option(
            "--stale-after",
            type=click.FloatRange(0.01, 60.0),
            default=0.5,
            show_default=True,
            help="Seconds after which a silent robot (or command) counts as stale.",
        ),
    ),
    (
        None,
        "match_timeout",
        click.option(
            "--match-timeout",
            type=click.FloatRange(0.1, 600.0),
            default=10.0,
            show_default=True,
            help="Seconds to wait for the robots' command subscriptions; none matched: stop.",
        ),
    ),
    (
        "ros",
        "connect",
        click.option(
            "--connect",
            multiple=True,
            metavar="ENDPOINT",
            help="A Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (an rmw_zenohd router).",
        ),
    ),
    (
        "ros",
        "listen",
        click.option(
            "--listen",
            multiple=True,
            metavar="ENDPOINT",
            help="A Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7448 (the other side connects)",
        ),
    ),
    (
        "ros",
        "scout",
        click.option("--scout", is_flag=True, help="Turn Zenoh's multicast scouting on."),
    ),
    (
        "ros",
        "domain",
        click.option(
            "--domain",
            type=click.IntRange(0, 232),
            default=0,
            show_default=True,
            help="ROS_DOMAIN_ID.",
        ),
    ),
    (
        "ros",
        "pose_topic",
        click.option(
            "--pose-topic",
            default="/uav{i}/pose",
            show_default=True,
            help="Pose topics ({i}: robot).",
        ),
    ),
    (
        "ros",
        "cmd_topic",
        click.option(
            "--cmd-topic", default="/uav{i}/cmd_vel", show_default=True, help="Command topics."
        ),
    ),
    (
        "ros",
        "sim_time",
        click.option(
            "--sim-time",
            is_flag=True,
            help="Lockstep: poses carry simulated time, every step waits for every robot.",
        ),
    ),
    (
        "ros",
        "distro",
        click.option(
            "--distro",
            type=click.Choice(["humble", "jazzy", "rolling"]),
            default="jazzy",
            show_default=True,
            help="The ROS 2 distribution whose rmw_zenoh keys and tokens to write.",
        ),
    ),
    (
        "mavlink",
        "mavlink",
        click.option(
            "--mavlink",
            metavar="URL",
            help="Fly MAVLink vehicles (PX4, ArduPilot) instead of ROS 2 robots: a "
            "pymavlink connection string, udpin:HOST:PORT (robot i on PORT + i), udpout:, "
            "tcp: or serial.",
        ),
    ),
    (
        "mavlink",
        "mavlink_shared",
        click.option(
            "--mavlink-shared",
            is_flag=True,
            help="Every vehicle on the one --mavlink connection, told apart by system ids 1…N.",
        ),
    ),
    (
        "mavlink",
        "mavlink_origins",
        click.option(
            "--mavlink-origin",
            "mavlink_origins",
            multiple=True,
            metavar="X,Y",
            help="Where a vehicle's local NED origin lies in the area, m (once for all, or "
            "once per robot; default the area's corner).",
        ),
    ),
)


def _refuse_others(values: dict[str, Any], own: Transport, what: str) -> None:
    """Another transport's own options, given to ``own``, refused by name."""
    given = [
        "--" + key.replace("_", "-")
        for other in TRANSPORTS
        if other is not own
        for key in other.marks
        if values.get(key)
    ]
    if given:
        raise click.UsageError(f"{what}: drop {', '.join(given)}")


# ROS 2 over Zenoh.


def _zenoh_read(values: dict[str, Any]) -> Any:
    from physfield.robots.link import LinkOptions

    _refuse_others(values, ZENOH, "these options are MAVLink's: give --mavlink")
    if not values["connect"] and not values["listen"] and not values["scout"]:
        raise click.UsageError(
            "give --connect or --listen (or --scout) so the robots can be reached"
        )
    keys = (*ZENOH.keys, "stale_after", "match_timeout")
    options = {key: values[key] for key in keys}
    options["lockstep"] = options.pop("sim_time")
    return LinkOptions(**options)


def _zenoh_team(options: Any, cfg: Config, arm: bool) -> Any:
    from physfield.robots.ros_team import RosTeam

    return RosTeam(options, cfg.agents.count, cfg.episode.physics_dt, "physfield_fly")


def _zenoh_play(cfg: Config, seed: int, options: Any, log: Callable[[str], None]) -> np.ndarray:
    from physfield.robots.standin import play_robots

    return play_robots(cfg, seed, options, log=log)


ZENOH = Transport(
    name="ros",
    extra="ros",
    marks=("connect", "listen", "scout", "sim_time"),
    picks=lambda values: True,
    read=_zenoh_read,
    team=_zenoh_team,
    play=_zenoh_play,
)


# MAVLink.


def _mavlink_read(values: dict[str, Any]) -> Any:
    from physfield.robots.mavlink import MavlinkOptions

    _refuse_others(values, MAVLINK, "--mavlink flies MAVLink vehicles in real time")
    parsed = []
    for text in values["mavlink_origins"]:
        try:
            x, y = (float(v) for v in text.split(","))
        except ValueError:
            raise click.BadParameter(
                f"{text!r} is not X,Y", param_hint="--mavlink-origin"
            ) from None
        parsed.append((x, y))
    return MavlinkOptions(
        values["mavlink"],
        shared=values["mavlink_shared"],
        origins=tuple(parsed),
        stale_after=values["stale_after"],
        match_timeout=values["match_timeout"],
    )


def _mavlink_team(options: Any, cfg: Config, arm: bool) -> Any:
    from physfield.robots.mavlink import MavlinkTeam

    return MavlinkTeam(replace(options, arm=arm), cfg)


def _mavlink_play(cfg: Config, seed: int, options: Any, log: Callable[[str], None]) -> np.ndarray:
    from physfield.robots.mavlink import play_vehicles

    return play_vehicles(cfg, seed, options, log=log)


MAVLINK = Transport(
    name="mavlink",
    extra="mavlink",
    marks=("mavlink_shared", "mavlink_origins"),
    picks=lambda values: values["mavlink"] is not None,
    read=_mavlink_read,
    team=_mavlink_team,
    play=_mavlink_play,
)

#: Tried in order: the first whose ``picks`` says so is the verb's.
TRANSPORTS: tuple[Transport, ...] = (MAVLINK, ZENOH)


def chosen(values: dict[str, Any]) -> tuple[Transport, Any]:
    """The transport the verb's option values choose, and its options object."""
    transport = next(t for t in TRANSPORTS if t.picks(values))
    return transport, transport.read(values)
