"""Episodes on a real Dask cluster (processes on 127.0.0.1): the same bits as a local run,
through lost workers, no workers, a lost scheduler and errors raised inside the core."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_evolve import SMALL, reproducible, small_cfg

import physfield as pf
from physfield.cli import worded
from physfield.compare import ControllerSpec, compare
from physfield.distributed import DaskBackend
from physfield.errors import ClusterError
from physfield.evolve import evolve


def backend(cluster: object, **kwargs: object) -> DaskBackend:
    return DaskBackend(cluster.address, **kwargs)  # type: ignore[attr-defined]


def test_evaluate_on_the_cluster_is_bit_identical(dask_cluster: object) -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 8.0})
    genomes = np.random.default_rng(1).standard_normal((7, pf.genome_size(cfg)))
    seeds = [3, 1, 4, 1, 5]
    counts: list[int] = []
    with backend(dask_cluster, task_seconds=0.0) as cluster:
        remote = cluster.evaluate(cfg, genomes, seeds, progress=counts.append)
        static = cluster.evaluate(cfg, None, seeds)
        one_seed_many_genomes = cluster.evaluate(cfg, genomes, [9])
    np.testing.assert_array_equal(remote, pf.evaluate(cfg, genomes, seeds))
    np.testing.assert_array_equal(static, pf.evaluate(cfg, None, seeds))
    np.testing.assert_array_equal(one_seed_many_genomes, pf.evaluate(cfg, genomes, [9]))
    # One task per episode here (task_seconds=0): progress counts every one, in order.
    assert counts == sorted(counts) and counts[-1] == 35 and len(counts) >= 2


def test_the_split_solver_is_bit_identical_on_the_cluster(dask_cluster: object) -> None:
    cfg = pf.Config().with_overrides(
        {
            "area.width": 30.0,
            "area.height": 30.0,
            "agents.count": 12,
            "field.solver": "split",
            "episode.duration": 6.0,
        }
    )
    genomes = np.random.default_rng(4).standard_normal((3, pf.genome_size(cfg)))
    with backend(dask_cluster, task_seconds=0.0) as cluster:
        remote = cluster.evaluate(cfg, genomes, [2, 7])
    np.testing.assert_array_equal(remote, pf.evaluate(cfg, genomes, [2, 7]))


def test_a_client_can_be_passed_in(dask_cluster: object) -> None:
    from distributed import Client

    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 4.0})
    with Client(dask_cluster.address, set_as_default=False) as client:  # type: ignore[attr-defined]
        result = DaskBackend(client).evaluate(cfg, None, [1, 2])
        assert client.status == "running"  # the backend does not close a client it was given
    np.testing.assert_array_equal(result, pf.evaluate(cfg, None, [1, 2]))


def test_compare_on_the_cluster_equals_local(dask_cluster: object) -> None:
    cfg = pf.Config.preset("paper").with_overrides({"episode.duration": 6.0})
    specs = [ControllerSpec("stico", "stico"), ControllerSpec("lawnmower", "lawnmower")]
    with backend(dask_cluster) as cluster:
        remote = compare(cfg, specs, [1, 2, 3], cluster)
    local = compare(cfg, specs, [1, 2, 3])
    for label in local:
        for a, b in zip(remote[label], local[label], strict=True):
            assert a.seed == b.seed
            np.testing.assert_array_equal(a.trajectory, b.trajectory)
            np.testing.assert_array_equal(a.visits, b.visits)


def test_errors_in_the_core_read_as_they_do_locally(dask_cluster: object) -> None:
    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 2.0})
    bad = np.full((2, pf.genome_size(cfg)), np.nan)
    with pytest.raises(pf.InputError) as local:
        pf.evaluate(cfg, bad, [1])
    with backend(dask_cluster) as cluster, pytest.raises(pf.InputError) as remote:
        cluster.evaluate(cfg, bad, [1])
    assert str(remote.value) == str(local.value) == "genomes[0]: element 0 is NaN (must be finite)"


def test_a_worker_with_another_physfield_is_refused(
    dask_cluster: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Only this process changes: the workers run their own (unpatched) physfield.
    monkeypatch.setattr(pf, "__version__", "0.0.0-other")
    with pytest.raises(ClusterError, match=r"^worker tcp://127\.0\.0\.1:\d+ has physfield .*"):
        backend(dask_cluster)


def test_evolve_on_the_cluster_equals_a_local_run(dask_cluster: object, tmp_path: Path) -> None:
    cfg = small_cfg()
    evolve(cfg, tmp_path / "local")
    address = dask_cluster.address  # type: ignore[attr-defined]
    result = subprocess.run(
        [
            *(sys.executable, "-m", "physfield.cli", "evolve", "--preset", "paper-30s", "--quiet"),
            *(f"--set={k}={v}" for k, v in SMALL.items()),
            *("--out", str(tmp_path / "cluster"), "--scheduler", address),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert reproducible(tmp_path / "cluster") == reproducible(tmp_path / "local")


def test_a_local_run_resumes_on_the_cluster(dask_cluster: object, tmp_path: Path) -> None:
    cfg = small_cfg(**{"evolution.optimizer": "cma"})
    evolve(cfg, tmp_path / "whole")

    def stop_after_two(record: object) -> None:
        if record.generation == 1:  # type: ignore[attr-defined]
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        evolve(cfg, tmp_path / "cut", on_generation=stop_after_two)
    with backend(dask_cluster) as remote:
        evolve(cfg, tmp_path / "cut", resume=True, backend=remote)
    assert reproducible(tmp_path / "cut") == reproducible(tmp_path / "whole")


def test_a_worker_killed_mid_run_changes_nothing(new_dask_cluster, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    cfg = small_cfg(**{"episode.duration": 10.0, "evolution.episodes_per_eval": 2})
    evolve(cfg, tmp_path / "local")
    cluster = new_dask_cluster(workers=2)
    killed: list[int] = []
    per_generation = cfg.evolution.population * cfg.evolution.episodes_per_eval

    def kill_mid_generation(done: int) -> None:
        # Generation 1 is running (its first task is back, others are out): kill a worker.
        if not killed and done > per_generation:
            cluster.kill_worker(0)
            killed.append(done)

    with backend(cluster, task_seconds=0.0) as remote:
        evolve(cfg, tmp_path / "cluster", backend=remote, on_episodes=kill_mid_generation)
    assert killed and killed[0] < 2 * per_generation
    assert cluster.workers[0].poll() is not None and cluster.workers[1].poll() is None
    assert reproducible(tmp_path / "cluster") == reproducible(tmp_path / "local")


def test_no_worker_left_stops_the_run_and_resume_finishes_it_locally(
    new_dask_cluster,  # type: ignore[no-untyped-def]
    tmp_path: Path,
) -> None:
    cfg = small_cfg()
    evolve(cfg, tmp_path / "local")
    cluster = new_dask_cluster(workers=2)

    def kill_all(record: object) -> None:
        if record.generation == 1:  # type: ignore[attr-defined]
            cluster.kill_worker(0)
            cluster.kill_worker(1)

    run = tmp_path / "cut"
    with backend(cluster, worker_wait=1.0) as remote, pytest.raises(ClusterError) as err:
        evolve(cfg, run, backend=remote, on_generation=kill_all)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"no Dask worker is connected to {cluster.address} (waited 1 s)")
    assert err.value.run == run and "the last checkpoint is intact" in message
    assert worded(err.value).endswith(f"continue with physfield evolve --resume {run}")
    evolve(cfg, run, resume=True)
    assert reproducible(run) == reproducible(tmp_path / "local")


def test_a_lost_scheduler_is_one_line(new_dask_cluster) -> None:  # type: ignore[no-untyped-def]
    cluster = new_dask_cluster(workers=1)
    cfg = pf.Config.preset("paper-30s").with_overrides({"episode.duration": 2.0})
    with backend(cluster, worker_wait=1.0) as remote:
        remote.evaluate(cfg, None, [1])
        cluster.kill_scheduler()
        with pytest.raises(ClusterError, match=r"^lost the Dask scheduler at tcp://127\.0\.0\.1"):
            remote.evaluate(cfg, None, [1, 2])


def test_no_scheduler_at_the_address_is_one_line(tmp_path: Path) -> None:
    result = subprocess.run(
        [
            *(sys.executable, "-m", "physfield.cli", "compare", "--preset", "paper"),
            *("--seeds", "2", "--scheduler", "tcp://127.0.0.1:9", "--worker-wait", "1"),
            *("--out", str(tmp_path)),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert result.stderr.startswith("error: --scheduler tcp://127.0.0.1:9: cannot connect")
    assert result.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("address", ["garbage", "foo://127.0.0.1:1", "tcp://127.0.0.1:port"])
def test_a_malformed_scheduler_address_is_one_line_at_once(tmp_path: Path, address: str) -> None:
    # Dask would raise deep inside Client and then wait out its timeout while closing;
    # the address is refused before any connection (the 30 s guard is far above that).
    result = subprocess.run(
        [
            *(sys.executable, "-m", "physfield.cli", "compare", "--preset", "paper"),
            *("--seeds", "2", "--scheduler", address, "--worker-wait", "60"),
            *("--out", str(tmp_path)),
        ],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith(f"error: --scheduler {address}: is not a scheduler address")
    assert result.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
