"""Episodes on a Dask cluster (the ``distributed`` extra): ``DaskBackend``.

The (genome, seed) grid is cut into blocks of about a second of work; each block is one
Dask task that calls the Rust batch on the worker with all of the worker's threads and the
GIL released. A task carries its own genomes (a few hundred bytes each) and seeds, so it
is a pure function of its arguments: whatever the cluster loses, Dask or this client can
run it again anywhere, with no scattered data to lose with a worker. Episodes draw only
from their own seeds, so the result is bit-identical to a local ``evaluate`` whatever the
cluster does (docs/clusters.md):

- a task whose worker dies runs again elsewhere (Dask's own recovery);
- a task Dask cancels or loses while its scheduler lives is submitted again;
- a task with no result for ``stall_seconds`` while workers are connected is submitted
  again, the first of the two results kept;
- a cluster with no worker, or a lost scheduler, is waited for ``worker_wait`` seconds and
  then reported in one line (``ClusterError``).
"""

from __future__ import annotations

import functools
import json
import math
import queue
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

import physfield
from physfield import _core
from physfield.backend import Progress, SimulateJob
from physfield.config import Config
from physfield.episode import Episode
from physfield.errors import ClusterError, MissingExtra
from physfield.simulation import checked_floats, checked_seeds, genome_size, simulate

__all__ = ["DaskBackend", "identity"]

#: About this much work per task: long enough that Dask's per-task cost (a few ms) is
#: noise, short enough that progress moves and a lost worker costs little.
TASK_SECONDS = 1.0

#: How long the cluster may give no result while workers are connected before the tasks
#: still out are submitted again: a backstop for a task Dask lost track of.
STALL_SECONDS = 120.0

#: How many times a task Dask gave up on as killing its workers is submitted again (each
#: time Dask tries it on a few workers) before it is reported.
KILLED_RESUBMITS = 10

#: Rough core time of one agent-step of the tiled batch on a current x86-64 core
#: (docs/performance.md); only used to size tasks.
AGENT_STEP_SECONDS = 0.25e-6


def _client_type() -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise MissingExtra("distributed", "a Dask scheduler") from None
    return Client


def _check_address(scheduler: str) -> None:
    """Refuses at once an address Dask cannot parse (Dask itself would raise deep inside
    ``Client`` and then wait out its timeout while it closes)."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(scheduler, strict=True)
        registry.get_backend(scheme)
        if scheme in ("tcp", "tls", "ws", "wss"):
            parse_host_port(location)
    except (ValueError, TypeError) as err:
        problem = f"is not a scheduler address like tcp://HOST:PORT ({err})"
        raise ClusterError(problem, scheduler=scheduler) from None


@functools.cache
def _defaults_fingerprint() -> str:
    """The default config's fingerprint, made once per process: every task checks it."""
    return Config().fingerprint()


def identity() -> dict[str, str]:
    """What must match between client and workers: the physfield and core versions."""
    return {"physfield": physfield.__version__, "core defaults": _defaults_fingerprint()}


@functools.lru_cache(maxsize=16)
def _worker_config(config_text: str) -> tuple[str, Config]:
    """The worker's own reading of a config, made once per config (and so compiled into
    the core once): its fingerprint and the config."""
    cfg = Config.from_dict(json.loads(config_text))
    return cfg.fingerprint(), cfg


def _checked(expected: dict[str, str], config_text: str, fingerprint: str) -> Config:
    """Runs on a worker: refuses a physfield or a config reading that differs from the
    client's, in one line that names both."""
    mine = identity()
    if mine != expected:
        raise ClusterError(
            f"worker has physfield {mine} but the client {expected}: install the same "
            f"physfield on every worker"
        )
    own, cfg = _worker_config(config_text)
    if own != fingerprint:
        raise ClusterError(
            f"worker reads the config as {own} but the client as {fingerprint}: install the "
            f"same physfield on every worker"
        )
    return cfg


def _worker_threads() -> int:
    from distributed import get_worker

    return max(1, int(get_worker().state.nthreads))


def _evaluate_block(
    expected: dict[str, str],
    config_text: str,
    fingerprint: str,
    genomes: np.ndarray | None,
    seeds: np.ndarray,
) -> np.ndarray:
    """One task: a block of the grid (its genomes × its seeds), on all of the worker's
    threads."""
    cfg = _checked(expected, config_text, fingerprint)
    # Arrays Dask deserializes may sit at unaligned offsets of a frame: copy where needed.
    block = None if genomes is None else np.require(genomes, None, "CA")
    seeds = np.require(seeds, None, "CA")
    return _core.evaluate(cfg.core(), block, seeds, _worker_threads(), None)


def _simulate_jobs(
    expected: dict[str, str],
    config_text: str,
    fingerprint: str,
    genome: np.ndarray | None,
    seeds: list[int],
) -> list[Episode]:
    """One task: recorded episodes of one config and genome on several seeds."""
    cfg = _checked(expected, config_text, fingerprint)
    return [simulate(cfg, genome, seed) for seed in seeds]


def _blocks(rows: int, cols: int, per_task: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Cuts a rows × cols grid into blocks of about ``per_task`` cells, whole rows where
    a row is smaller than that, row-major."""
    if cols >= per_task:
        col_step, row_step = per_task, 1
    else:
        col_step, row_step = cols, max(1, per_task // cols)
    return [
        ((r, min(r + row_step, rows)), (c, min(c + col_step, cols)))
        for r in range(0, rows, row_step)
        for c in range(0, cols, col_step)
    ]


def episode_seconds(cfg: Config) -> float:
    """An estimate of one episode's core time, to size tasks."""
    steps = cfg.episode.duration / cfg.episode.physics_dt
    return steps * cfg.agents.count * AGENT_STEP_SECONDS


class DaskBackend:
    """Episodes on the Dask cluster at ``scheduler`` (``tcp://HOST:PORT``, or a
    ``distributed.Client``). ``worker_wait``: seconds to wait for a worker (or the
    scheduler) before giving up with ``ClusterError``. ``task_seconds``: about how much
    work goes into one task (smaller: finer progress and cheaper lost workers, more
    per-task overhead; 0: one episode per task). ``stall_seconds``: how long the cluster
    may give no result, with workers connected, before the tasks still out are submitted
    again (at least 50 times what a task's episodes should take)."""

    def __init__(
        self,
        scheduler: Any,
        worker_wait: float = 60.0,
        task_seconds: float = TASK_SECONDS,
        stall_seconds: float = STALL_SECONDS,
    ) -> None:
        client_type = _client_type()
        self.worker_wait = float(worker_wait)
        self.task_seconds = float(task_seconds)
        self.stall_seconds = float(stall_seconds)
        self._own_client = not isinstance(scheduler, client_type)
        if self._own_client:
            _check_address(scheduler)
            try:
                self.client = client_type(
                    scheduler, timeout=min(self.worker_wait, 30.0), set_as_default=False
                )
            except (OSError, TimeoutError) as err:
                problem = f"cannot connect ({err or type(err).__name__})"
                raise ClusterError(problem, scheduler=scheduler) from None
        else:
            self.client = scheduler
        self.address = str(self.client.scheduler.address)
        self._identity = identity()
        try:
            self._check_workers()
        except BaseException:
            self.close()
            raise

    def _check_workers(self) -> None:
        """Refuses, in one line, a connected worker whose physfield differs from ours."""
        for worker, theirs in self.client.run(identity).items():
            if theirs != self._identity:
                raise ClusterError(
                    f"worker {worker} has physfield {theirs} but this client "
                    f"{self._identity}: install the same physfield on every worker"
                )

    def close(self) -> None:
        if self._own_client:
            self.client.close()

    def __enter__(self) -> DaskBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _threads(self) -> int:
        try:
            return max(1, sum(self.client.nthreads().values()))
        except (OSError, TimeoutError):
            return 1

    def _episodes_per_task(self, cfg: Config) -> int:
        """Episodes of ``cfg`` in about ``task_seconds`` of work (at least one)."""
        return max(1, int(self.task_seconds / max(episode_seconds(cfg), 1e-9)))

    def _per_task(self, cfg: Config, episodes: int) -> int:
        """Episodes per task: about ``task_seconds`` each, and at least one task per thread
        of the cluster so that every worker gets some."""
        by_time = self._episodes_per_task(cfg)
        by_threads = math.ceil(episodes / self._threads())
        return max(1, min(by_time, by_threads))

    def _config(self, cfg: Config) -> tuple[str, str]:
        return json.dumps(cfg.model_dump(mode="json")), cfg.fingerprint()

    def evaluate(
        self,
        cfg: Config,
        genomes: np.ndarray | None,
        seeds: Sequence[int] | np.ndarray,
        progress: Progress | None = None,
    ) -> np.ndarray:
        seed_array = checked_seeds("seeds", seeds, 1)
        genes = None if genomes is None else checked_floats("genomes", genomes, 2)
        if genes is not None and genes.shape[1] != genome_size(cfg):
            raise physfield.InputError(
                f"genomes: must have {genome_size(cfg)} columns, got {genes.shape[1]}"
            )
        rows = 1 if genes is None else len(genes)
        out = np.empty((rows, len(seed_array)))
        if out.size == 0:
            return out
        blocks = _blocks(rows, len(seed_array), self._per_task(cfg, out.size))
        text, fingerprint = self._config(cfg)
        self._wait_for_workers()
        tasks = [
            (
                _evaluate_block,
                self._identity,
                text,
                fingerprint,
                None if genes is None else genes[r[0] : r[1]].copy(),
                seed_array[c[0] : c[1]].copy(),
            )
            for r, c in blocks
        ]
        sizes = [(r[1] - r[0]) * (c[1] - c[0]) for r, c in blocks]
        stall = self._stall_seconds(cfg, max(sizes))
        results = self._gather(tasks, sizes, progress, stall)
        for (r, c), block in zip(blocks, results, strict=True):
            out[r[0] : r[1], c[0] : c[1]] = block
        return out

    def simulate_many(
        self, jobs: Sequence[SimulateJob], progress: Progress | None = None
    ) -> list[Episode]:
        # Jobs of one config and genome in a row go out together, a task's worth at a time.
        groups: list[tuple[Config, np.ndarray | None, list[int]]] = []
        for cfg, genome, seed in jobs:
            last = groups[-1] if groups else None
            per_task = self._episodes_per_task(cfg)
            if (
                last is not None
                and last[0] is cfg
                and last[1] is genome
                and len(last[2]) < per_task
            ):
                last[2].append(int(seed))
            else:
                groups.append((cfg, genome, [int(seed)]))
        tasks = []
        for cfg, genome, seeds in groups:
            text, fingerprint = self._config(cfg)
            tasks.append((_simulate_jobs, self._identity, text, fingerprint, genome, seeds))
        sizes = [len(g[2]) for g in groups]
        stall = max((self._stall_seconds(g[0], len(g[2])) for g in groups), default=0.0)
        self._wait_for_workers()
        results = self._gather(tasks, sizes, progress, stall)
        return [ep for episodes in results for ep in episodes]

    def _stall_seconds(self, cfg: Config, episodes: int) -> float:
        """How long a task may give no result, while workers are connected, before it is
        submitted again: far beyond what its episodes should take on a slow, busy core."""
        return max(self.stall_seconds, 50.0 * episodes * episode_seconds(cfg))

    def _wait_for_workers(self) -> None:
        """Returns once a worker is connected, or raises ``ClusterError`` after
        ``worker_wait`` seconds without one (or without the scheduler)."""
        waited = time.monotonic()
        while (problem := self._problem()) is not None:
            if time.monotonic() - waited >= self.worker_wait:
                raise ClusterError(f"{problem} (waited {self.worker_wait:g} s)")
            time.sleep(0.25)

    def _problem(self) -> str | None:
        """Why the cluster cannot make progress now, or None."""
        if self.client.status != "running":
            return f"lost the Dask scheduler at {self.address}"
        try:
            if not self.client.nthreads():
                return f"no Dask worker is connected to {self.address}"
        except (OSError, TimeoutError):
            return f"lost the Dask scheduler at {self.address}"
        return None

    def _submit(self, task: tuple[Any, ...]) -> Any:
        return self.client.submit(*task, pure=False)

    def _gather(
        self,
        tasks: list[tuple[Any, ...]],
        sizes: list[int],
        progress: Progress | None,
        stall: float,
    ) -> list[Any]:
        """Each task's result in order, counting finished episodes into ``progress``: a
        task Dask cancels or loses while its scheduler lives, or one that gives nothing for
        ``stall`` seconds, is submitted again; the first error a task raises on a worker is
        raised here as it was."""
        from distributed.scheduler import KilledWorker

        # Futures report here as they finish (from the client's thread), so a result is
        # seen at once, and the wait between reports checks the cluster's health.
        finished_queue: queue.SimpleQueue[tuple[int, Any]] = queue.SimpleQueue()

        def submit(i: int) -> Any:
            future = self._submit(tasks[i])
            future.add_done_callback(lambda f, i=i: finished_queue.put((i, f)))
            return future

        futures: list[list[Any]] = [[submit(i)] for i in range(len(tasks))]
        results: list[Any] = [None] * len(tasks)
        remaining = set(range(len(tasks)))
        finished = 0
        stuck_since: float | None = None
        last_news = time.monotonic()
        try:
            while remaining:
                try:
                    i, future = finished_queue.get(timeout=0.25)
                except queue.Empty:
                    problem = self._problem()
                    now = time.monotonic()
                    if problem is None:
                        stuck_since = None
                        if now - last_news >= stall:
                            # No word for far too long with workers there: ask again.
                            for k in sorted(remaining):
                                futures[k].append(submit(k))
                            last_news = now
                    elif stuck_since is None:
                        stuck_since = now
                    elif now - stuck_since >= self.worker_wait:
                        raise ClusterError(f"{problem} (waited {self.worker_wait:g} s)") from None
                    continue
                if i not in remaining:
                    continue  # a task asked for twice: the first result is kept
                last_news = time.monotonic()
                if future.status in ("cancelled", "lost") or _was_cancelled(future):
                    if self.client.status != "running":
                        raise ClusterError(f"lost the Dask scheduler at {self.address}")
                    # Dask gave the task up (its worker left with what it needed): again.
                    futures[i].append(submit(i))
                    continue
                try:
                    results[i] = future.result()
                except KilledWorker as err:
                    # Dask gives a task up once its workers died under it a few times: under
                    # churn that is bad luck, and it runs again; a task that kills every
                    # worker it meets, again and again, is reported.
                    if len(futures[i]) <= KILLED_RESUBMITS:
                        futures[i].append(submit(i))
                        continue
                    raise ClusterError(
                        f"a task killed every worker it ran on ({err}); see the workers' logs"
                    ) from None
                remaining.discard(i)
                finished += sizes[i]
                stuck_since = None
                if progress is not None:
                    progress(finished)
        finally:
            if self.client.status == "running":
                spare = [f for k in range(len(tasks)) for f in futures[k] if f.status == "pending"]
                if spare:
                    self.client.cancel(spare)
        return results


def _was_cancelled(future: Any) -> bool:
    """Whether a finished future's error is Dask's cancellation (not the task's own)."""
    from concurrent.futures import CancelledError

    if future.status != "error":
        return False
    try:
        error = future.exception(timeout=0)
    except CancelledError:
        return True
    except Exception:
        return False
    return isinstance(error, CancelledError) or type(error).__name__ == "FutureCancelledError"
