from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

import physfield as pf


@pytest.fixture
def short_cfg() -> pf.Config:
    """The paper preset cut to 10 s, so a test episode takes milliseconds."""
    return pf.Config.preset("paper").with_overrides({"episode.duration": 10.0})


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[object]:
    """A scheduler and two 1-thread workers on 127.0.0.1, shared by a module's tests that
    leave it whole; stopped at the end even when a test fails."""
    from dask_cluster import DaskCluster

    cluster = DaskCluster(tmp_path_factory.mktemp("dask"))
    try:
        yield cluster
    finally:
        cluster.stop()


@pytest.fixture
def new_dask_cluster(tmp_path: Path) -> Iterator[Callable[..., object]]:
    """Starts clusters of its own for a test that kills parts of them; all stopped after."""
    from dask_cluster import DaskCluster

    started: list[DaskCluster] = []

    def start(workers: int = 2) -> DaskCluster:
        started.append(DaskCluster(tmp_path / f"dask-{len(started)}", workers))
        return started[-1]

    try:
        yield start
    finally:
        for cluster in started:
            cluster.stop()
