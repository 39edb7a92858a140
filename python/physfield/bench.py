"""``python -m physfield.bench``: the core's speed figures, measured from Python.

Prints medians of repeated runs: the field kernel per agent–generator pair (one thread),
one ``paper`` episode on one core and its real-time factor, the cost of a call with a
tiny batch, drawing a random map against a ``maps-30s`` episode, a ``local-30s`` episode
(local comms) against the same with global comms, ``evaluate`` throughput on one core
versus all cores, with ``--evolve`` the paper's full 50 × 20 runs, with ``--cluster`` a
Dask cluster on this machine against local ``evaluate``, with ``--paths`` path
distance against the straight line on the office, and with ``--sensing`` maps sensed in
flight against known ones, per controller.
"""

from __future__ import annotations

import os

# One thread for the global pool, so the kernel figure is per core; evaluate() below
# builds its own pools. Must be set before the extension first uses rayon.
os.environ.setdefault("RAYON_NUM_THREADS", "1")

import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import physfield as pf
from physfield import _core
from physfield.backend import LocalBackend


def median_seconds(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``repeats`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


class _TimedBackend(LocalBackend):
    """All cores, with the seconds spent flying episodes summed."""

    def __init__(self) -> None:
        super().__init__()
        self.seconds = 0.0

    def evaluate(self, *args: Any, **kwargs: Any) -> np.ndarray:
        start = time.perf_counter()
        try:
            return super().evaluate(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start


def evolution_seconds(preset: str, repeats: int) -> list[tuple[float, float]]:
    """Wall time of whole ``evolve`` runs (50 × 20 and the final comparison), all cores,
    each with evolution's own share of its generations: the time outside the episodes
    (the optimizer's step, the records and the checkpoint of every generation)."""
    from physfield.evolve import evolve

    os.environ["RAYON_NUM_THREADS"] = str(os.cpu_count() or 1)
    runs = []
    for i in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            backend = _TimedBackend()
            marks: list[tuple[float, float]] = []
            start = time.perf_counter()
            evolve(
                pf.Config.preset(preset).with_overrides({"evolution.seed": i}),
                tmp,
                on_generation=lambda _, b=backend, m=marks: m.append(
                    (time.perf_counter(), b.seconds)
                ),
                backend=backend,
            )
            total = time.perf_counter() - start
            generations, episodes = marks[-1][0] - start, marks[-1][1]
            runs.append((total, (generations - episodes) / generations))
    return runs


def cluster_figures(repeats: int = 11) -> None:
    """A ``paper-30s`` GA generation (50 × 4 episodes) on Dask clusters of one and two
    1-thread worker processes (LocalCluster, 127.0.0.1), and local ``evaluate`` on as
    many threads, interleaved so that the machine's noise falls on all alike."""
    from distributed import Client, LocalCluster

    from physfield.distributed import DaskBackend

    cfg = pf.Config.preset("paper-30s")
    population = np.random.default_rng(0).standard_normal((50, pf.genome_size(cfg)))
    seeds = [11, 12, 13, 14]
    episodes = population.shape[0] * len(seeds)
    times: dict[str, list[float]] = {}
    for workers in (1, 2):
        with (
            LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                worker_dashboard_address="127.0.0.1:0",
            ) as cluster,
            Client(cluster, set_as_default=False) as client,
        ):
            backend = DaskBackend(client)
            result = backend.evaluate(cfg, population, seeds)  # warm-up: imports, caches
            local = pf.evaluate(cfg, population, seeds, threads=workers)
            assert (result == local).all(), "the cluster's result differs from the local one"
            for _ in range(repeats):
                start = time.perf_counter()
                backend.evaluate(cfg, population, seeds)
                middle = time.perf_counter()
                pf.evaluate(cfg, population, seeds, threads=workers)
                end = time.perf_counter()
                times.setdefault(f"cluster {workers}", []).append(middle - start)
                times.setdefault(f"local {workers}", []).append(end - middle)
    med = {name: statistics.median(t) for name, t in times.items()}
    for name, t in med.items():
        print(f"{name:>10}: {t * 1e3:7.1f} ms per generation, {episodes / t:6.1f} episodes/s")
    print(
        f"2 workers against 1: {med['cluster 1'] / med['cluster 2']:.2f}x the episodes per "
        f"second; cluster overhead on 2 cores: "
        f"{100 * (med['cluster 2'] / med['local 2'] - 1):+.1f}% against local evaluate"
    )


def env_figures(repeats: int = 5) -> None:
    """The RL environments' batched steps: ``coverage_v0.batch`` with 1024 environments of
    5 agents (0.1 s control steps) on all cores, and ``FieldVectorEnv`` with 64; the share
    of each batched step's wall time spent outside the core (Python, conversions)."""
    from physfield.envs import FieldVectorEnv, coverage_v0

    cores = os.cpu_count() or 1
    rng = np.random.default_rng(0)
    episode = pf.Config().episode
    physics_per_step = round(episode.control_interval / episode.physics_dt)
    for threads in sorted({1, cores}):
        batch = coverage_v0.batch(1024, threads=threads)
        actions = rng.uniform(-1, 1, (1024, batch.agents, 2))
        rates, overheads = [], []
        for r in range(repeats):
            batch.reset(seed=r)
            batch.step(actions)  # warm-up
            core, start = batch.core_seconds, time.perf_counter()
            steps = 100
            for _ in range(steps):
                batch.step(actions)
            wall = time.perf_counter() - start
            rates.append(1024 * steps / wall)
            overheads.append(1 - (batch.core_seconds - core) / wall)
        print(
            f"coverage_v0.batch(1024), {threads} thread(s): "
            f"{statistics.median(rates):,.0f} environment steps/s "
            f"({physics_per_step * statistics.median(rates):,.0f} arena-steps/s), Python overhead "
            f"{100 * statistics.median(overheads):.1f}% of the step (median of {repeats})"
        )
    env = FieldVectorEnv(64)
    actions = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
    rates = []
    for r in range(repeats):
        env.reset(seed=r)
        start = time.perf_counter()
        for _ in range(10):
            env.step(actions)
        rates.append(64 * 10 / (time.perf_counter() - start))
    print(
        f"FieldVectorEnv(64), {cores} thread(s): {statistics.median(rates):,.0f} decisions/s "
        f"({env.config.policy.field_update_interval:g} s of simulated flight each)"
    )


def comms_cost_ratios(repeats: int = 9) -> dict[str, tuple[float, float]]:
    """Per controller, the median one-core cost of a ``local-30s`` episode (5 agents, 5 m,
    20% loss) and of the same episode with global comms, measured interleaved."""
    local = pf.Config.preset("local-30s")
    rng = np.random.default_rng(1)
    genome = rng.standard_normal((1, pf.genome_size(local)))
    seeds = [1, 2, 3, 4]
    out = {}
    for kind in ("physfield", "coverage-field", "pherphys", "stico", "lawnmower"):
        mine = local.with_overrides({"controller.kind": kind})
        pair = (mine, mine.with_overrides({"comms.mode": "global"}))
        genes = genome if kind == "physfield" else None
        out[kind] = interleaved_medians(pair, genes, seeds, repeats)
    return out


def interleaved_medians(
    pair: tuple[pf.Config, pf.Config],
    genes: np.ndarray | None,
    seeds: list[int],
    repeats: int,
    fresh: bool = False,
) -> tuple[float, float]:
    """The median one-core cost per episode of ``evaluate`` on ``seeds`` for each config of
    ``pair``, timed in turn ``repeats`` times after a warm-up round, so that the
    machine's noise falls on both alike. ``fresh``: each round on seeds of its own (a map
    drawn for a seed, and its path field, is kept for that seed's next episodes)."""
    times: tuple[list[float], list[float]] = ([], [])
    for r in range(repeats + 1):
        round_seeds = [s + 1000 * r for s in seeds] if fresh else seeds
        for cfg, spent in zip(pair, times, strict=True):
            start = time.perf_counter()
            pf.evaluate(cfg, genes, round_seeds, threads=1)
            spent.append((time.perf_counter() - start) / len(seeds))
    return statistics.median(times[0][1:]), statistics.median(times[1][1:])


#: The controllers a sensed map's cost is measured for (``sensing_figures``).
SENSED_KINDS = (
    "physfield",
    "coverage-field",
    "frontier",
    "lawnmower",
    "correlated-walk",
    "pherphys",
    "stico",
)


def sensing_cost_ratios(
    preset: str, repeats: int = 5, seeds: tuple[int, ...] = (1, 2), fresh: bool = False
) -> dict[str, tuple[float, float]]:
    """Per controller, the median one-core cost of an episode of ``preset`` with its
    obstacles sensed in flight and of the same episode with them known, interleaved: the
    same maps flown round after round (as a generation's genomes fly them), or with
    ``fresh`` maps flown once each (as held-out tests fly them)."""
    sensed = pf.Config.preset(preset).with_overrides({"sensing.obstacles": "sensed"})
    genome = np.random.default_rng(3).standard_normal((1, pf.genome_size(sensed)))
    out = {}
    for kind in SENSED_KINDS:
        mine = sensed.with_overrides({"controller.kind": kind})
        pair = (mine, mine.with_overrides({"sensing.obstacles": "known"}))
        genes = genome if kind == "physfield" else None
        out[kind] = interleaved_medians(pair, genes, list(seeds), repeats, fresh)
    return out


def sensing_figures() -> None:
    """A sensed episode against a known one, per controller, on random maps and floor
    plans (the budget: at most 2x), on maps flown again and on maps flown once."""
    for fresh in (False, True):
        maps = "maps flown once" if fresh else "the same maps again"
        for preset in ("unknown-maps", "unknown-rooms"):
            for kind, (sensed, known) in sensing_cost_ratios(preset, fresh=fresh).items():
                print(
                    f"{preset} episode ({kind}, {maps}), one core: sensed "
                    f"{sensed * 1e3:.0f} ms, known {known * 1e3:.0f} ms ({sensed / known:.2f}x)"
                )


def path_figures(repeats: int = 5) -> None:
    """Path distance against the straight line, side by side in one run: building the
    office's path field (one core and all), what it can grow to, and a 4-minute office
    episode of the field and of the hand-set field in each mode, on one core, interleaved;
    then the path field of a floor plan of ``rooms``, built afresh for every plan."""
    office = pf.Config.preset("office")
    cores = os.cpu_count() or 1
    for threads in sorted({1, cores}):
        builds = [_core.path_field_cost(office.core(), 0, threads) for _ in range(repeats)]
        seconds = statistics.median(b[0] for b in builds)
        _, memory, corners = builds[0]
        print(
            f"path field (office, {len(office.area.file_obstacles)} boxes, {corners} corners): "
            f"built in {seconds * 1e3:.1f} ms on {threads} thread(s), at most "
            f"{memory / 2**20:.1f} MiB"
        )
    genome = np.random.default_rng(2).standard_normal((1, pf.genome_size(office)))
    for kind in ("physfield", "coverage-field"):
        path = office.with_overrides({"controller.kind": kind})
        pair = (path, path.with_overrides({"field.distance": "euclidean"}))
        genes = genome if kind == "physfield" else None
        times: tuple[list[float], list[float]] = ([], [])
        for cfg in pair:
            pf.evaluate(cfg, genes, [1], threads=1)  # the office's path field, built once
        for _ in range(repeats):
            for cfg, spent in zip(pair, times, strict=True):
                start = time.perf_counter()
                pf.evaluate(cfg, genes, [1], threads=1)
                spent.append(time.perf_counter() - start)
        p, e = statistics.median(times[0]), statistics.median(times[1])
        print(
            f"office episode (240 s, {kind}), one core: path {p * 1e3:.0f} ms, "
            f"euclidean {e * 1e3:.0f} ms ({p / e:.2f}x)"
        )
    rooms = pf.Config.preset("rooms")
    builds = [_core.path_field_cost(rooms.core(), seed, 1) for seed in range(repeats)]
    print(
        f"path field (a rooms plan): built in {statistics.median(b[0] for b in builds) * 1e3:.1f}"
        f" ms on one core, at most {max(b[1] for b in builds) / 2**20:.1f} MiB "
        f"({statistics.median(b[2] for b in builds)} corners)"
    )


def occupancy_load_seconds(side: int = 4000, repeats: int = 3) -> float:
    """Median time to make a ``Config`` from a ``side`` × ``side`` ROS map (0.05 m: a
    200 m floor of 10 m rooms with 0.2 m walls and 1.5 m doors, some of it unknown): the
    image read, thresholded, merged into boxes and validated by the core."""
    from PIL import Image

    from physfield import sections

    img = np.full((side, side), 254, np.uint8)
    for k in range(0, side, 200):  # walls every 10 m, a door in each 10 m of wall
        img[k : k + 4, :] = 0
        img[:, k : k + 4] = 0
        for d in range(100, side, 200):
            img[k : k + 4, d : d + 30] = 254
            img[d : d + 30, k : k + 4] = 254
    img[: side // 4, : side // 4] = 205  # unknown
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        Image.fromarray(img).save(f"{tmp}/big.pgm")
        yaml = f"{tmp}/big.yaml"
        with open(yaml, "w") as f:
            f.write("image: big.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
        for _ in range(repeats):
            sections.read_area_file.cache_clear()  # read the file afresh every time
            start = time.perf_counter()
            pf.Config.from_dict({"area": {"occupancy": yaml}, "coverage": {"cell": 1.0}})
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(
    evolve: bool = False,
    cluster: bool = False,
    envs: bool = False,
    paths: bool = False,
    sensing: bool = False,
) -> None:
    if sensing:
        sensing_figures()
        return
    if paths:
        path_figures()
        return
    if envs:
        # The environments build their own thread pools; the global one stays at 1.
        env_figures()
        return
    if cluster:
        cluster_figures()
        return
    if evolve:
        # Real time of the original (ROS + Gazebo at 1x): 1000 episodes of 30 s or 120 s.
        for preset, original in (
            ("paper-30s", "; the original took 8.3 h"),
            ("paper", "; the original took 33 h"),
            ("coverage", ", the cheapest shipped recipe (CMA-ES)"),
        ):
            runs = evolution_seconds(preset, 3)
            times = [t for t, _ in runs]
            print(
                f"evolve --preset {preset} (50 x 20): median {statistics.median(times):.1f} s "
                f"of {len(times)} runs ({', '.join(f'{t:.1f}' for t in times)}){original}; "
                f"evolution's own share of the generations: median "
                f"{100 * statistics.median(o for _, o in runs):.1f}%"
            )
        return
    cfg = pf.Config.preset("paper")
    rng = np.random.default_rng(0)
    # As many generators as the paper grid and its border ring (22 x 22); the kernel's
    # cost does not depend on where they are.
    generators = rng.uniform(-0.5, 20.5, (22 * 22, 2))
    weights = rng.uniform(-100, 100, len(generators))
    agents = rng.uniform(0, 20, (2000, 2))
    t_kernel = median_seconds(lambda: pf.field_force(agents, generators, weights), 15)
    ns_per_pair = t_kernel / (len(agents) * len(generators)) * 1e9
    print(f"kernel: {ns_per_pair:.2f} ns per agent-generator pair (one thread)")

    genome = rng.standard_normal((1, pf.genome_size(cfg)))
    t_episode = median_seconds(lambda: pf.evaluate(cfg, genome, [1], threads=1), 9)
    print(
        f"episode (paper, 120 s): {t_episode * 1e3:.1f} ms on one core, "
        f"{cfg.episode.duration / t_episode:,.0f}x real time"
    )

    maps = pf.Config.preset("maps-30s")
    map_seeds = np.arange(1000, dtype=np.uint64)
    t_map = median_seconds(lambda: pf.draw_maps(maps, map_seeds), 5) / len(map_seeds)
    map_genome = rng.standard_normal((1, pf.genome_size(maps)))
    map_episodes = list(range(16))
    t_map_episode = median_seconds(
        lambda: pf.evaluate(maps, map_genome, map_episodes, threads=1), 5
    ) / len(map_episodes)
    print(
        f"maps (maps-30s): a map drawn with its reachability check in {t_map * 1e6:.0f} µs, "
        f"{100 * t_map / t_map_episode:.1f}% of a 30 s episode ({t_map_episode * 1e3:.2f} ms "
        "on one core)"
    )

    # Calls whose work is tiny (6 physics steps): what is left is the cost of the call.
    tiny = cfg.with_overrides({"episode.duration": 0.1})
    t_tiny = median_seconds(lambda: pf.evaluate(tiny, genome, [1], threads=1), 300)
    t_size = median_seconds(lambda: pf.genome_size(tiny), 2000)
    print(
        f"tiny calls (a 0.1 s episode): evaluate {t_tiny * 1e6:.0f} µs, "
        f"genome_size {t_size * 1e6:.1f} µs (the config is compiled once, not per call)"
    )

    print(f"areas: {occupancy_load_seconds():.2f} s to load a 4000 x 4000 occupancy map")

    ratios = comms_cost_ratios()
    print(
        "local comms (local-30s, 5 agents) against global, one core: "
        + ", ".join(
            f"{kind} {loc * 1e3:.1f}/{glob * 1e3:.1f} ms ({loc / glob:.2f}x)"
            for kind, (loc, glob) in ratios.items()
        )
    )

    short = pf.Config.preset("paper-30s")
    population = rng.standard_normal((16, pf.genome_size(short)))
    seeds = [1, 2]
    episodes = len(population) * len(seeds)
    cores = os.cpu_count() or 1
    t_one = median_seconds(lambda: pf.evaluate(short, population, seeds, threads=1), 5)
    t_all = median_seconds(lambda: pf.evaluate(short, population, seeds, threads=cores), 5)
    print(
        f"evaluate ({episodes} x 30 s episodes): {episodes / t_one:.1f} episodes/s on 1 core, "
        f"{episodes / t_all:.1f} on {cores} cores, speed-up {t_one / t_all:.2f}x"
    )


if __name__ == "__main__":
    main(
        evolve="--evolve" in sys.argv,
        cluster="--cluster" in sys.argv,
        envs="--envs" in sys.argv,
        paths="--paths" in sys.argv,
        sensing="--sensing" in sys.argv,
    )
