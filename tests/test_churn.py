"""A cluster under churn, as a real one is when nodes are lost and replaced: worker
processes SIGKILLed from outside while fresh ones join, on 127.0.0.1. While a worker lives
no run stops or hangs, and every result equals the local run bit for bit (docs/clusters.md).
Every wait polls, and every run is bounded by the test's own deadline."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
from test_evolve import reproducible, small_cfg

import physfield as pf
from physfield.compare import ControllerSpec, compare
from physfield.distributed import DaskBackend
from physfield.evolve import evolve


def cfg_of_churn() -> pf.Config:
    # Ten generations of 16 × 4 two-minute episodes: about a second a generation here.
    return small_cfg(
        **{
            "episode.duration": 120.0,
            "evolution.population": 16,
            "evolution.generations": 10,
            "evolution.episodes_per_eval": 4,
        }
    )


class Churn:
    """Kills the oldest live worker and starts a fresh one every ``every`` seconds, in a
    thread, until stopped (or ``times`` replacements)."""

    def __init__(self, cluster: object, every: float, times: int = 1000) -> None:
        self.cluster, self.every, self.times = cluster, every, times
        self.replaced = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Churn:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=30)

    def _run(self) -> None:
        while self.replaced < self.times and not self._stop.wait(self.every):
            live = [i for i, w in enumerate(self.cluster.workers) if w.poll() is None]  # type: ignore[attr-defined]
            self.cluster.kill_worker(live[0])  # type: ignore[attr-defined]
            self.cluster.add_worker(f"fresh-{self.replaced}")  # type: ignore[attr-defined]
            self.replaced += 1


def test_a_worker_killed_from_outside_mid_generation_with_a_fresh_one_joining(
    new_dask_cluster,  # type: ignore[no-untyped-def]
    tmp_path: Path,
) -> None:
    cfg = cfg_of_churn()
    evolve(cfg, tmp_path / "local")
    cluster = new_dask_cluster(workers=2)
    per_generation = cfg.evolution.population * cfg.evolution.episodes_per_eval
    killed: list[int] = []

    def kill_mid_generation(done: int) -> None:
        # Generation 2 is out (its first tasks back): a node is lost and another joins.
        if not killed and done > 2 * per_generation:
            cluster.kill_worker(0)
            cluster.add_worker("fresh")
            killed.append(done)

    with DaskBackend(cluster.address, worker_wait=60, task_seconds=0.0) as remote:
        evolve(cfg, tmp_path / "cluster", backend=remote, on_episodes=kill_mid_generation)
    assert killed and cluster.workers[0].poll() is not None
    assert reproducible(tmp_path / "cluster") == reproducible(tmp_path / "local")


def test_ten_generations_with_a_worker_replaced_every_few_seconds_equal_the_local_run(
    new_dask_cluster,  # type: ignore[no-untyped-def]
    tmp_path: Path,
) -> None:
    cfg = cfg_of_churn()
    evolve(cfg, tmp_path / "local")
    cluster = new_dask_cluster(workers=2)
    remote = DaskBackend(cluster.address, worker_wait=60, task_seconds=0.25)
    with remote, Churn(cluster, 2.0) as churn:
        evolve(cfg, tmp_path / "cluster", backend=remote)
    assert churn.replaced >= 2, churn.replaced  # the churn went on through the run
    assert reproducible(tmp_path / "cluster") == reproducible(tmp_path / "local")


def test_compare_under_churn_equals_local(new_dask_cluster) -> None:  # type: ignore[no-untyped-def]
    cfg = pf.Config.preset("paper").with_overrides({"episode.duration": 20.0})
    specs = [ControllerSpec(k, k) for k in ("lawnmower", "stico", "correlated-walk")]
    seeds = list(range(12))
    local = compare(cfg, specs, seeds)
    cluster = new_dask_cluster(workers=2)
    with DaskBackend(cluster.address, task_seconds=0.0) as remote, Churn(cluster, 0.5, 4):
        remote_results = compare(cfg, specs, seeds, backend=remote)
    for label in local:
        for a, b in zip(local[label], remote_results[label], strict=True):
            assert np.array_equal(a.trajectory, b.trajectory, equal_nan=True), label


def test_the_last_worker_lost_and_a_new_one_within_the_wait_the_run_goes_on(
    new_dask_cluster,  # type: ignore[no-untyped-def]
    tmp_path: Path,
) -> None:
    cfg = cfg_of_churn().with_overrides({"evolution.generations": 4})
    evolve(cfg, tmp_path / "local")
    cluster = new_dask_cluster(workers=1)
    back: list[float] = []

    def lose_the_only_worker(record: object) -> None:
        if record.generation == 1:  # type: ignore[attr-defined]
            cluster.kill_worker(0)

            def rejoin() -> None:
                time.sleep(2.0)  # no worker at all for a while
                cluster.add_worker("back")
                back.append(time.monotonic())

            threading.Thread(target=rejoin, daemon=True).start()

    with DaskBackend(cluster.address, worker_wait=60) as remote:
        evolve(cfg, tmp_path / "cluster", backend=remote, on_generation=lose_the_only_worker)
    assert back and cluster.workers[0].poll() is not None
    assert reproducible(tmp_path / "cluster") == reproducible(tmp_path / "local")


def test_a_task_dask_cancels_is_submitted_again_while_the_scheduler_lives(
    dask_cluster: object,
) -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 3.0})
    genomes = np.random.default_rng(0).standard_normal((3, pf.genome_size(cfg)))
    expected = pf.evaluate(cfg, genomes, [1, 2])
    with DaskBackend(dask_cluster.address) as remote:  # type: ignore[attr-defined]
        submit = remote._submit
        given_up: list[int] = []

        def first_given_up(task: tuple[object, ...]) -> object:
            future = submit(task)
            if not given_up:
                given_up.append(1)
                remote.client.cancel([future])  # as Dask does when a task's inputs are gone
            return future

        remote._submit = first_given_up  # type: ignore[method-assign]
        got = remote.evaluate(cfg, genomes, [1, 2])
    assert given_up and np.array_equal(got, expected)
