"""Speed of one physfield build, printed as JSON: 64 ``paper`` episodes on one thread, and
calls with tiny batches. Run it against two builds in turn (``PYTHONPATH`` pointing at the
other's ``python/`` directory) to compare them side by side (docs/performance.md)."""

import json
import statistics
import time

import numpy as np

import physfield as pf

cfg = pf.Config.preset("paper")
g = np.random.default_rng(0).standard_normal((1, pf.genome_size(cfg)))
seeds = np.arange(64, dtype=np.uint64)
pf.evaluate(cfg, g, seeds[:4], threads=1)
t64 = []
for _ in range(5):
    t = time.perf_counter()
    pf.evaluate(cfg, g, seeds, threads=1)
    t64.append((time.perf_counter() - t) / 64 * 1e3)
tiny = cfg.with_overrides({"episode.duration": 0.1})


def per_call(f, n):
    f()
    runs = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            f()
        runs.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(runs)


out = {
    "evaluate_64_ms_per_episode": statistics.median(t64),
    "tiny_evaluate_us": per_call(lambda: pf.evaluate(tiny, g, seeds[:1], threads=1), 300),
    "tiny_simulate_us": per_call(lambda: pf.simulate(tiny, g[0], 1), 300),
    "genome_size_us": per_call(lambda: pf.genome_size(tiny), 2000),
}
print(json.dumps(out))
