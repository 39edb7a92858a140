"""``physfield fly`` and ``physfield robots``: a controller flying ROS 2 robots over Zenoh,
and a stand-in team to fly (the ``ros`` extra)."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
import numpy as np

from physfield.cli.options import (
    flown_genome,
    genome_option,
    live_port_option,
    load_config,
    require_extra,
    seed_option,
    with_config_options,
)
from physfield.genomes import GenomeSource

if TYPE_CHECKING:
    from physfield.robots.link import LinkOptions
    from physfield.robots.mavlink import MavlinkOptions


LINK_KEYS = (
    "connect",
    "listen",
    "scout",
    "domain",
    "pose_topic",
    "cmd_topic",
    "sim_time",
    "stale_after",
    "distro",
    "match_timeout",
)


def link_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """Where the Zenoh session goes, the topics and the clock, as both verbs take them:
    handed to the verb as one ``link`` (a ``LinkOptions``)."""
    options = [
        click.option(
            "--connect",
            multiple=True,
            metavar="ENDPOINT",
            help="A Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (an rmw_zenohd router).",
        ),
        click.option(
            "--listen",
            multiple=True,
            metavar="ENDPOINT",
            help="A Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7448 (the other side connects)",
        ),
        click.option("--scout", is_flag=True, help="Turn Zenoh's multicast scouting on."),
        click.option(
            "--domain",
            type=click.IntRange(0, 232),
            default=0,
            show_default=True,
            help="ROS_DOMAIN_ID.",
        ),
        click.option(
            "--pose-topic",
            default="/uav{i}/pose",
            show_default=True,
            help="Pose topics ({i}: robot).",
        ),
        click.option(
            "--cmd-topic", default="/uav{i}/cmd_vel", show_default=True, help="Command topics."
        ),
        click.option(
            "--sim-time",
            is_flag=True,
            help="Lockstep: poses carry simulated time, every step waits for every robot.",
        ),
        click.option(
            "--stale-after",
            type=click.FloatRange(0.01, 60.0),
            default=0.5,
            show_default=True,
            help="Seconds after which a silent robot (or command) counts as stale.",
        ),
        click.option(
            "--distro",
            type=click.Choice(["humble", "jazzy", "rolling"]),
            default="jazzy",
            show_default=True,
            help="The ROS 2 distribution whose rmw_zenoh keys and tokens to write.",
        ),
        click.option(
            "--match-timeout",
            type=click.FloatRange(0.1, 600.0),
            default=10.0,
            show_default=True,
            help="Seconds to wait for the robots' command subscriptions; none matched: stop.",
        ),
        click.option(
            "--mavlink",
            metavar="URL",
            help="Fly MAVLink vehicles (PX4, ArduPilot) instead of ROS 2 robots: a pymavlink "
            "connection string, udpin:HOST:PORT (robot i on PORT + i), udpout:, tcp: or serial.",
        ),
        click.option(
            "--mavlink-shared",
            is_flag=True,
            help="Every vehicle on the one --mavlink connection, told apart by system ids 1…N.",
        ),
        click.option(
            "--mavlink-origin",
            "mavlink_origins",
            multiple=True,
            metavar="X,Y",
            help="Where a vehicle's local NED origin lies in the area, m (once for all, or once "
            "per robot; default the area's corner).",
        ),
    ]

    @functools.wraps(f)
    def verb(**kwargs: Any) -> Any:
        values = {key: kwargs.pop(key) for key in LINK_KEYS}
        mavlink = [kwargs.pop(k) for k in ("mavlink", "mavlink_shared", "mavlink_origins")]
        if mavlink[0] is not None:
            return f(link=_mavlink_options(values, *mavlink), **kwargs)
        if not values["connect"] and not values["listen"] and not values["scout"]:
            raise click.UsageError(
                "give --connect or --listen (or --scout) so the robots can be reached"
            )
        values["lockstep"] = values.pop("sim_time")
        return f(link=_link_options(**values), **kwargs)

    for option in reversed(options):
        verb = option(verb)
    return verb


def _mavlink_options(
    values: dict[str, Any], url: str, shared: bool, origins: tuple[str, ...]
) -> Any:
    """``MavlinkOptions`` from the verb's options; Zenoh's and lockstep refused by name."""
    from physfield.robots.mavlink import MavlinkOptions

    if values["connect"] or values["listen"] or values["scout"]:
        raise click.UsageError(
            "--mavlink flies MAVLink vehicles: drop --connect, --listen, --scout"
        )
    if values["sim_time"]:
        raise click.UsageError("--mavlink flies in real time: drop --sim-time")
    parsed = []
    for text in origins:
        try:
            x, y = (float(v) for v in text.split(","))
        except ValueError:
            raise click.BadParameter(
                f"{text!r} is not X,Y", param_hint="--mavlink-origin"
            ) from None
        parsed.append((x, y))
    return MavlinkOptions(
        url,
        shared=shared,
        origins=tuple(parsed),
        stale_after=values["stale_after"],
        match_timeout=values["match_timeout"],
    )


def _link_options(**values: Any) -> Any:
    from physfield.robots.link import LinkOptions

    return LinkOptions(**values)


@click.command("fly")
@with_config_options
@genome_option(
    "The evolved field: a run directory (whose config is used), best.npz, .npy, "
    "policy.json or shipped:RECIPE. Without it, the preset's shipped field where one ships, "
    "else the config's controller (--set controller.kind=...).",
    required=False,
)
@seed_option("Episode seed: the map, the initial field and the noise.", 0, maximum=2**64 - 1)
@link_options
@click.option(
    "--fail-after",
    type=click.FloatRange(0.01, 3600.0),
    default=5.0,
    show_default=True,
    help="Seconds unheard after which a robot is failed for the controller (real time).",
)
@click.option(
    "--arm",
    is_flag=True,
    help="MAVLink: arm each vehicle and switch it to offboard (PX4) or guided (ArduPilot) "
    "mode. Without it PhysField never does either: the pilot does.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Record what was flown as OUT/episode.npz (plot, animate and export --mcap read it).",
)
@click.option("--live", is_flag=True, help="Serve the flight on a Foxglove WebSocket (127.0.0.1).")
@live_port_option()
def fly_command(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    genome: GenomeSource | None,
    seed: int,
    link: LinkOptions | MavlinkOptions,
    fail_after: float,
    arm: bool,
    out: Path | None,
    live: bool,
    live_port: int,
) -> None:
    """Fly a controller on ROS 2 robots over Zenoh: PoseStamped in, Twist out, for the
    config's duration. Ctrl-C, a lost router and any error send zero commands first."""
    from physfield.robots.mavlink import MavlinkOptions

    mavlink = isinstance(link, MavlinkOptions)
    require_extra("mavlink" if mavlink else "ros", "physfield fly")
    if live:
        require_extra("viz", "--live")
    from physfield.robots.fly import fly

    cfg, genes, _ = flown_genome(load_config(preset, config_file, sets, run=genome), preset, genome)
    team: Any
    if isinstance(link, MavlinkOptions):
        from physfield.robots.mavlink import MavlinkTeam

        team = MavlinkTeam(dataclasses.replace(link, arm=arm), cfg)
    else:
        from physfield.robots.ros_team import RosTeam

        team = RosTeam(link, cfg.agents.count, cfg.episode.physics_dt, "physfield_fly")
    server = None
    try:
        on_sample = on_map = on_grids = None
        if live:
            from physfield import viz

            server = viz.LiveServer(cfg, port=live_port)
            on_sample, on_map = server.sample, server.set_map
            on_grids = functools.partial(_live_grids, server)
            click.echo(f"live: ws://127.0.0.1:{server.port} (Foxglove or Lichtblick)", err=True)
        result = fly(
            cfg,
            genes,
            seed,
            team,
            lockstep=getattr(link, "lockstep", False),
            stale_after=link.stale_after,
            match_timeout=link.match_timeout,
            fail_after=fail_after,
            on_sample=on_sample,
            on_map=on_map,
            on_grids=on_grids,
        )
    finally:
        if server is not None:
            server.stop()
        team.close()
    ep = result.episode
    click.echo(
        f"flew {cfg.episode.duration:g} s: coverage {ep.coverage_m2:.1f} m² "
        f"({100 * ep.coverage_fraction:.1f}%)"
    )
    if len(result.latencies_ms):
        p50, p99 = np.percentile(result.latencies_ms, [50, 99])
        click.echo(
            f"loop latency, pose received to command sent: p50 {p50:.2f} ms, p99 {p99:.2f} ms; "
            f"missed control steps {result.missed_steps}"
        )
    if result.stale:
        click.echo(
            f"stale robots: {len(result.stale)} times ({sorted({r for _, r in result.stale})})"
        )
    if out is not None:
        path = ep.save(out / "episode.npz")
        click.echo(f"wrote {path}")


def _live_grids(server: Any, t: float, pilot: Any) -> None:
    """The pilot's field and coverage grids on the live server."""
    visits, m2, fraction = pilot.coverage()
    server.grids(t, pilot.generators, pilot.field_weights(), visits, (m2, fraction))


@click.command("robots")
@with_config_options
@seed_option(
    "Episode seed: the map, start positions and failures of the robots.", 0, maximum=2**64 - 1
)
@link_options
def robots_command(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    seed: int,
    link: LinkOptions | MavlinkOptions,
) -> None:
    """A stand-in team for fly: PhysField's physics plays the robots, publishing their
    poses and obeying their commands over Zenoh, in real time or in lockstep."""
    from physfield.robots.mavlink import MavlinkOptions

    require_extra("mavlink" if isinstance(link, MavlinkOptions) else "ros", "physfield robots")
    cfg = load_config(preset, config_file, sets)
    log = functools.partial(click.echo, err=True)
    if isinstance(link, MavlinkOptions):
        from physfield.robots.mavlink import play_vehicles

        trajectory = play_vehicles(cfg, seed, link, log=log)
    else:
        from physfield.robots.standin import play_robots

        trajectory = play_robots(cfg, seed, link, log=log)
    click.echo(
        f"played {cfg.agents.count} robots for {cfg.episode.duration:g} s "
        f"({len(trajectory)} samples)"
    )
