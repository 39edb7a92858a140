"""``physfield bench``: the speed figures."""

from __future__ import annotations

from pathlib import Path

import click

from physfield.scale import SIDES


@click.command("bench")
@click.option("--evolve", is_flag=True, help="Time whole 50 × 20 evolve runs instead (minutes).")
@click.option(
    "--cluster",
    is_flag=True,
    help="Time a GA generation on local Dask clusters of 1 and 2 workers against local "
    "evaluate instead (needs the distributed extra).",
)
@click.option(
    "--envs",
    is_flag=True,
    help="Time the RL environments' batched steps instead (needs the rl extra).",
)
@click.option(
    "--paths",
    is_flag=True,
    help="Time path distance against the straight line instead: the office's path field "
    "(build time, memory) and its 4-minute episodes in both modes, and a floor plan's field.",
)
@click.option(
    "--sensing",
    is_flag=True,
    help="Time episodes on maps sensed in flight against the same maps known, per controller, "
    "on unknown-maps and unknown-rooms, on maps flown again and on maps flown once, instead.",
)
@click.option(
    "--flight",
    is_flag=True,
    help="Time episodes with each flight section on (wind, a fixed-wing airframe, position "
    "noise, all three) against the same episodes without it, per controller, instead.",
)
@click.option(
    "--worlds",
    is_flag=True,
    help="Time every benchmark world instead: its evolved field and its planner, ms per "
    "agent-minute and each stage's share (Rapier, policy, field, controller, coverage, "
    "sensing), from counters in the core, on one core.",
)
@click.option(
    "--json",
    "json_out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="With --worlds: write the figures to this JSON file.",
)
@click.option(
    "--against",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="With --worlds: also print each figure over the one in this saved JSON file.",
)
@click.option(
    "--scale",
    is_flag=True,
    help="Time 30 s episodes on squares of 20 to 320 m at the paper's density instead: "
    "direct sum, split solver and the correlated-walk floor, with the split force error "
    "and memory (minutes).",
)
@click.option(
    "--sides",
    default=",".join(f"{s:g}" for s in SIDES),
    show_default=True,
    help="With --scale: the squares' sides, metres, comma-separated.",
)
@click.option("--repeats", default=3, show_default=True, help="With --scale: timed rounds.")
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="With --scale: write scale.json and scale.png (the log–log figure) here.",
)
def command(
    evolve: bool,
    cluster: bool,
    envs: bool,
    paths: bool,
    sensing: bool,
    flight: bool,
    worlds: bool,
    json_out: Path | None,
    against: Path | None,
    scale: bool,
    sides: str,
    repeats: int,
    out: Path | None,
) -> None:
    """Print the speed figures: field kernel per pair, one paper episode on one core, local
    comms against global, and evaluate throughput on one core versus all (criterion has
    the same in cargo bench)."""
    if flight:
        from physfield.flight_costs import print_flight_figures

        print_flight_figures()
        return
    if worlds:
        import json

        from physfield.files import read_text
        from physfield.world_costs import print_table, world_costs

        saved = None
        if against is not None:
            try:
                saved = json.loads(read_text(against, "saved figures"))
            except json.JSONDecodeError as err:
                raise click.BadParameter(
                    f"is not JSON ({err.msg})", param_hint="--against"
                ) from None
        print_table(world_costs(), saved, json_out)
        return
    if scale:
        from physfield import scale as scaling

        try:
            values = tuple(float(v) for v in sides.split(","))
        except ValueError:
            message = f"must be numbers separated by commas, got {sides!r}"
            raise click.BadParameter(message, param_hint="--sides") from None
        if not values or any(not 8.0 <= v <= 640.0 for v in values):
            message = f"each side must be in [8, 640] m, got {sides!r}"
            raise click.BadParameter(message, param_hint="--sides")
        if repeats < 1:
            raise click.BadParameter(f"must be at least 1, got {repeats}", param_hint="--repeats")
        scaling.print_table(scaling.scale_table(values, repeats, out))
        return
    from physfield import bench

    bench.main(evolve=evolve, cluster=cluster, envs=envs, paths=paths, sensing=sensing)
