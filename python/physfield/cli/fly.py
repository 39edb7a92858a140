"""``physfield fly`` and ``physfield robots``: a controller flying a team of robots, and a
stand-in team to fly, over any transport of ``transports.py`` (ROS 2 over Zenoh: the
``ros`` extra; MAVLink: the ``mavlink`` extra)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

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
from physfield.cli.transports import OPTIONS, Transport, chosen
from physfield.genomes import GenomeSource


def link_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """Every transport's options (``transports.py``), as both verbs take them: handed to the
    verb as one ``link``, the transport the options choose and its options object."""

    @functools.wraps(f)
    def verb(**kwargs: Any) -> Any:
        values = {key: kwargs.pop(key) for _, key, _ in OPTIONS}
        return f(link=chosen(values), **kwargs)

    for _, _, option in reversed(OPTIONS):
        verb = option(verb)
    return verb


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
    link: tuple[Transport, Any],
    fail_after: float,
    arm: bool,
    out: Path | None,
    live: bool,
    live_port: int,
) -> None:
    """Fly a controller on ROS 2 robots over Zenoh (PoseStamped in, Twist out) or MAVLink
    vehicles, for the config's duration. Ctrl-C, a lost link and any error send zero
    commands first."""
    transport, options = link
    require_extra(transport.extra, "physfield fly")
    if live:
        require_extra("viz", "--live")
    from physfield.robots.fly import fly

    cfg, genes, _ = flown_genome(load_config(preset, config_file, sets, run=genome), preset, genome)
    if cfg.energy.capacity > 0:
        # A modelled battery would send real vehicles home on a guess: refused until the
        # vehicles' own battery readings feed the return rule.
        raise click.UsageError(
            "energy.capacity: batteries are simulated only; physfield fly does not read real "
            "ones yet (set energy.capacity = 0)"
        )
    team = transport.team(options, cfg, arm)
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
            stale_after=options.stale_after,
            match_timeout=options.match_timeout,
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
    link: tuple[Transport, Any],
) -> None:
    """A stand-in team for fly: PhysField's physics plays the robots, publishing their
    poses and obeying their commands (over Zenoh, in real time or in lockstep, or as MAVLink
    vehicles)."""
    transport, options = link
    require_extra(transport.extra, "physfield robots")
    cfg = load_config(preset, config_file, sets)
    log = functools.partial(click.echo, err=True)
    trajectory = transport.play(cfg, seed, options, log)
    click.echo(
        f"played {cfg.agents.count} robots for {cfg.episode.duration:g} s "
        f"({len(trajectory)} samples)"
    )
