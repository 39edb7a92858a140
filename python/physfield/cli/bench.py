"""``physfield bench``: the speed figures."""

from __future__ import annotations

import click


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
def command(evolve: bool, cluster: bool, envs: bool) -> None:
    """Print the speed figures: field kernel per pair, one paper episode on one core, and
    evaluate throughput on one core versus all (criterion has the same in cargo bench)."""
    from physfield import bench

    bench.main(evolve=evolve, cluster=cluster, envs=envs)
