"""``physfield simulate``: one recorded episode."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from physfield.cli.figures import try_figures
from physfield.cli.options import (
    flown_genome,
    genome_option,
    live_port_option,
    load_config,
    out_option,
    require_extra,
    seed_option,
    with_config_options,
)
from physfield.genomes import GenomeSource
from physfield.registry import kinds
from physfield.simulation import genome_size, simulate


@click.command("simulate")
@with_config_options
@click.option(
    "--controller",
    type=click.Choice(kinds()),
    default=None,
    help="The controller to fly (default: the config's controller.kind, the evolved field).",
)
@genome_option(
    "Genome: a .npy, an .npz with a 'genome' array (a run's best.npz), a run directory "
    "(whose config is used), an exported policy.json, or shipped:RECIPE (a genome shipped "
    "with PhysField). Default: the preset's shipped field, where one ships.",
    required=False,
)
@click.option(
    "--random",
    "random_genome",
    is_flag=True,
    help="Use a random genome, genes ~ N(0, 1) drawn from the seed.",
)
@seed_option("Episode seed: initial weights, start positions, noise.", 0, maximum=2**64 - 1)
@out_option("runs/episode", "Directory for episode.npz.")
@click.option(
    "--live",
    is_flag=True,
    help="Then play the episode over and over on a Foxglove WebSocket (127.0.0.1) until "
    "Ctrl-C. Needs the viz extra.",
)
@live_port_option()
@click.option(
    "--live-speed",
    type=click.FloatRange(0.01, 1000.0),
    default=1.0,
    show_default=True,
    help="Playback speed for --live, times real time.",
)
def command(
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    controller: str | None,
    genome: GenomeSource | None,
    random_genome: bool,
    seed: int,
    out: Path,
    live: bool,
    live_port: int,
    live_speed: float,
) -> None:
    """Run one episode and save it as OUT/episode.npz.

    The evolved field flies --genome, --random, or else the preset's shipped field where
    one ships; with none of them the field is static: the random initial weights are never
    updated.
    """
    if genome and random_genome:
        raise click.UsageError("give --genome or --random, not both")
    if live:
        require_extra("viz", "--live")
    cfg = load_config(preset, config_file, sets, run=genome)
    if controller is not None:
        cfg = cfg.with_overrides({"controller.kind": controller})
    if random_genome:
        genes, kind = np.random.default_rng(seed).standard_normal(genome_size(cfg)), "random genome"
    else:
        cfg, genes, kind = flown_genome(cfg, preset, genome)
    ep = simulate(cfg, genes, seed)
    path = ep.save(out / "episode.npz")

    def figures() -> list[Path]:
        from physfield.figures import episode_figures

        return episode_figures(ep, out / "figures")

    made = try_figures(figures)
    if cfg.controller.kind != "physfield":
        kind = cfg.controller.kind
    click.echo(
        f"coverage {ep.coverage_m2:.1f} m² ({100 * ep.coverage_fraction:.1f}%) in "
        f"{cfg.episode.duration:g} s, {kind}, seed {seed}"
    )
    if cfg.comms.mode == "local":
        c = ep.comms
        click.echo(
            f"local comms: {c['messages']:,} messages ({c['message_bytes'] / 1e3:,.0f} kB), "
            f"{c['messages_delivered']:,} received; beliefs {c['belief_staleness']:.1f} s stale "
            f"and {100 * c['belief_known']:.0f}% complete on average; "
            f"{c['stale_redundant_m2']:.0f} m² covered again unknowingly"
        )
    click.echo(f"simulated {ep.realtime_factor:,.0f}× faster than real time")
    click.echo(f"wrote {path}" + (f" and {len(made)} figures in {out / 'figures'}" if made else ""))
    if live:
        from physfield import viz

        server = viz.LiveServer(cfg, port=live_port)
        click.echo(
            f"live: ws://127.0.0.1:{server.port} (Foxglove or Lichtblick); Ctrl-C stops", err=True
        )
        try:
            viz.replay(ep, server, live_speed)
        finally:
            server.stop()
