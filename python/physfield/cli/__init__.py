"""The ``physfield`` command line: one module per verb, registered here, and ``main``,
which words every PhysField error as one line in the CLI's own terms."""

from __future__ import annotations

import click

from physfield.cli import (
    bench,
    benchmark,
    compare,
    evolve,
    experiment,
    export,
    figures,
    fly,
    report,
    simulate,
)
from physfield.errors import ArgumentError, ClusterError, Interrupted, PhysFieldError, RunError

__all__ = ["cli", "main", "worded"]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """PhysField: multi-agent area coverage with dynamic global potential fields."""


for verb in (
    simulate.command,
    figures.plot_command,
    figures.animate_command,
    experiment.group,
    bench.command,
    benchmark.command,
    compare.command,
    evolve.command,
    export.command,
    fly.fly_command,
    fly.robots_command,
    report.command,
):
    cli.add_command(verb)


def worded(err: PhysFieldError) -> str:
    """A library error in the CLI's terms: the argument named as its option, the way on
    named as a command."""
    resume = "continue with physfield evolve --resume {}"
    if isinstance(err, Interrupted):
        return f"{err.problem}; {resume.format(err.path)}"
    if isinstance(err, ArgumentError):
        option = "--" + err.argument.replace("_", "-")
        text = f"{option} {err.value}: {err.problem}"
        if isinstance(err, RunError) and err.resumable:
            text += f"; {resume.format(err.path)}"
        return text
    if isinstance(err, ClusterError):
        text = f"--scheduler {err.scheduler}: {err.message}" if err.scheduler else err.message
        if err.run is not None:
            text += f": {resume.format(err.run)}"
        return text
    return str(err)


def main() -> None:
    """Entry point: runs the CLI, turning PhysField errors into one-line messages."""
    try:
        cli(standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):
        raise SystemExit(130) from None
    except click.ClickException as err:
        hint = " (see --help)" if isinstance(err, click.UsageError) else ""
        click.echo(f"error: {err.format_message()}{hint}", err=True)
        raise SystemExit(err.exit_code) from None
    except Interrupted as err:
        click.echo(worded(err), err=True)
        raise SystemExit(130) from None
    except PhysFieldError as err:
        click.echo(f"error: {worded(err)}", err=True)
        raise SystemExit(2) from None
    except OSError as err:
        click.echo(f"error: {err}", err=True)
        raise SystemExit(1) from None
