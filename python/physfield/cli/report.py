"""``physfield report``: an evolution run as one page to look at."""

from __future__ import annotations

from pathlib import Path

import click

from physfield.cli.options import require_extra


@click.command("report")
@click.argument("run", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="The page to write (default: RUN/report.html).",
)
def command(run: Path, out: Path | None) -> None:
    """Write RUN/report.html: one self-contained page (figures embedded) with the run's
    learning curve, its best genome's figures, its summary against random genomes and the
    static field, its config and the command; readable on a laptop and a phone."""
    require_extra("plot", "the report's figures")
    from physfield.report import run_report

    click.echo(str(run_report(run, out)))
