"""``physfield export``: a genome as a torch program and a JSON policy, for robots; or
an episode as an MCAP file for Foxglove (``--mcap``)."""

from __future__ import annotations

from pathlib import Path

import click

from physfield.cli.options import (
    load_config,
    out_option,
    require_extra,
    with_config_options,
)
from physfield.files import read_genome


@click.command("export")
@click.argument("source", type=click.Path(exists=True, path_type=Path))
@with_config_options
@out_option(
    None,
    "The torch.export file to write (e.g. policy.pt2; the JSON goes beside it), or with "
    "--mcap the MCAP file.",
    file=True,
)
@click.option(
    "--mcap",
    is_flag=True,
    help="SOURCE is an episode.npz (or a directory holding one): write it as an MCAP file "
    "with Foxglove schemas. Needs the viz extra.",
)
def command(
    source: Path,
    preset: str | None,
    config_file: Path | None,
    sets: tuple[str, ...],
    out: Path,
    mcap: bool,
) -> None:
    """Export a genome for a robot: SOURCE is a run directory (whose config is used unless
    --preset or --config is given) or a genome file.

    Writes OUT, a torch.export program that maps (M, inputs) float64 inputs to (M,) new
    generator weights and loads with plain torch (torch.export.load(OUT).module()), and
    OUT.json, the weights with their layout for robots without torch. Needs the torch extra.
    """
    if mcap:
        require_extra("viz", "export --mcap")
        from physfield import viz
        from physfield.episode import Episode

        written = viz.export_mcap(Episode.load(source), out)
        click.echo(f"wrote {written} (open it in Foxglove or Lichtblick)")
        return
    require_extra("torch", "export")
    from physfield.torch import export_policy

    cfg = load_config(preset, config_file, sets, run=source)
    program, weights = export_policy(cfg, read_genome(source), out)
    click.echo(f"wrote {program} and {weights}")
