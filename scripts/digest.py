"""A digest of what the shipped presets give: every preset × controller on two seeds (the
recorded episode's arrays), ``evaluate`` of two genomes, and steps of both RL environments.
Run it before and after a change that should leave every bit alone, and compare:

    python scripts/digest.py > before.txt   # on the old build
    python scripts/digest.py > after.txt    # on the new one
    diff before.txt after.txt               # nothing: the change kept every bit

``--quick`` leaves out the swarm presets (320 agents) and the 4-minute ones.
"""

from __future__ import annotations

import argparse
import hashlib

import numpy as np

import physfield as pf
from physfield.config import CONTROLLERS
from physfield.registry import controller

SEEDS = (0, 1)


def _hash(*arrays: object) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


def episode_digest(ep: pf.Episode) -> str:
    return _hash(
        ep.trajectory,
        ep.coverage_curve,
        ep.visits,
        ep.field_weights,
        [ep.collisions, ep.distance_flown],
        ep.failure_times,
        ep.detection_times,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    for name in pf.presets():
        cfg = pf.Config.preset(name)
        if args.quick and (name.startswith("swarm") or cfg.episode.duration > 120):
            continue
        genome = np.random.default_rng(0).standard_normal(pf.genome_size(cfg))
        for kind in CONTROLLERS:
            if controller(kind).needs_targets and cfg.targets.count == 0:
                continue
            try:
                c = cfg.with_overrides({"controller.kind": kind})
            except pf.ConfigError:  # not built for this world (the lawnmower on sensed maps)
                print(name, kind, "refused")
                continue
            for seed in SEEDS:
                print(name, kind, seed, episode_digest(pf.simulate(c, genome, seed=seed)))
        scores = pf.evaluate(cfg, np.stack([genome, -genome]), seeds=list(SEEDS))
        print(name, "evaluate", _hash(scores))
    try:
        from physfield.envs import FieldEnv, coverage_v0
    except ImportError:
        return
    for name in ("paper-30s", "maps-30s", "local-30s"):
        cfg = pf.Config.preset(name)
        env = FieldEnv(cfg)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(1)
        rows = [obs]
        for _ in range(5):
            obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            rows += [obs, [reward]]
        print(name, "FieldEnv", _hash(*rows))
        pz = coverage_v0.parallel_env(config=cfg)
        obs, _ = pz.reset(seed=3)
        rows = [obs[a] for a in pz.agents]
        for _ in range(20):
            acts = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in pz.agents}
            obs, rewards, *_ = pz.step(acts)
            rows += [obs[a] for a in pz.agents] + [list(rewards.values())]
        print(name, "coverage_v0", _hash(*rows))


if __name__ == "__main__":
    main()
