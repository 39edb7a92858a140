"""Stable-Baselines3 PPO on the vectorized ``FieldEnv``: the paper's problem (set every
generator's weight every 2 s) learned by RL instead of evolution, on the same world.

    pip install 'physfield[rl,ppo]'
    python examples/ppo_field.py --minutes 5 --out runs/ppo
    python examples/ppo_field.py --decisions 240 --envs 2 --out runs/ppo-short

Trains for ``--minutes`` of wall time, or for ``--decisions`` field decisions (a budget
that does not depend on how busy the machine is), on ``--preset`` (default ``paper-30s``,
the task the GA and CMA-ES evolve on), then scores the deterministic policy on the
evolution's 20 test seeds (``physfield.evolve.test_seeds(0, 20)``) and writes
``learning_curve.csv``, ``learning_curve.png`` and ``summary.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

import physfield as pf
from physfield.envs import FieldEnv, FieldVectorEnv
from physfield.evolve import test_seeds
from physfield.stats import describe


class FieldVecEnv(VecEnv):
    """SB3's VecEnv over ``FieldVectorEnv``: flat observations, and SB3's own autoreset
    (the reset observation returned with the last step, the last one in ``infos``)."""

    def __init__(self, num_envs: int, cfg: pf.Config, seed: int) -> None:
        self.env = FieldVectorEnv(num_envs, cfg)
        import gymnasium as gym

        obs = self.env.single_observation_space
        flat = gym.spaces.Box(
            obs.low.reshape(-1),
            obs.high.reshape(-1),
            dtype=np.float32,  # type: ignore[attr-defined]
        )
        super().__init__(num_envs, flat, self.env.single_action_space)
        self._seed = seed
        self._actions: np.ndarray | None = None
        self.episode_returns: list[float] = []
        self._returns = np.zeros(num_envs)

    def reset(self) -> np.ndarray:
        obs, _ = self.env.reset(seed=self._seed)
        self._seed = None  # later resets draw fresh seeds from the env's generator
        self._returns[:] = 0
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.clip(actions, -1.0, 1.0)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, _ = self.env.step(self._actions)
        self._returns += rewards
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        flat = obs.reshape(self.num_envs, -1)
        if done.all():
            for i in range(self.num_envs):
                infos[i] = {"terminal_observation": flat[i], "TimeLimit.truncated": True}
            self.episode_returns += self._returns.tolist()
            self._returns[:] = 0
            flat = self.env.reset()[0].reshape(self.num_envs, -1)
        return flat, rewards.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.env, attr_name)] * self.num_envs

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list:
        return [getattr(self.env, method_name)(*args, **kw)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * self.num_envs


class Curve(BaseCallback):
    """Mean return of the episodes finished since the last rollout, against time."""

    def __init__(self, env: FieldVecEnv, started: float, minutes: float | None) -> None:
        super().__init__()
        self.env, self.started, self.minutes = env, started, minutes
        self.rows: list[tuple[int, float, float]] = []

    def _on_step(self) -> bool:
        if self.minutes is None:
            return True  # a budget in decisions: learn() stops by itself
        return time.perf_counter() - self.started < self.minutes * 60

    def _on_rollout_end(self) -> None:
        if self.env.episode_returns:
            mean = float(np.mean(self.env.episode_returns))
            self.env.episode_returns.clear()
            wall = time.perf_counter() - self.started
            self.rows.append((self.num_timesteps, wall, mean))
            print(f"{self.num_timesteps:>8} decisions  {wall:6.0f} s  return {mean:6.1f} m²")


def score(act: Any, cfg: pf.Config, seeds: np.ndarray) -> list[float]:
    """Covered m² (start cells included) on each seed of the policy ``act(obs) -> action``."""
    covered = []
    for seed in seeds:
        env = FieldEnv(cfg)
        obs, _ = env.reset(seed=int(seed))
        truncated = False
        while not truncated:
            obs, _, _, truncated, info = env.step(np.clip(act(obs.reshape(-1)), -1, 1))
        covered.append(info["covered_m2"])
    return covered


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="paper-30s")
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--minutes", type=float, help="wall time to train (default 5)")
    budget.add_argument("--decisions", type=int, help="field decisions to train, all envs")
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/ppo"))
    args = parser.parse_args()
    if args.decisions is None and args.minutes is None:
        args.minutes = 5.0

    cfg = pf.Config.preset(args.preset)
    env = FieldVecEnv(args.envs, cfg, args.seed)
    decisions = round(cfg.episode.duration / cfg.policy.field_update_interval)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=4 * decisions,
        batch_size=4 * decisions * args.envs // 4,
        n_epochs=10,
        learning_rate=3e-4,
        gamma=0.99,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    started = time.perf_counter()
    curve = Curve(env, started, args.minutes)
    model.learn(total_timesteps=args.decisions or 10**9, callback=curve)
    train_seconds = time.perf_counter() - started

    test = test_seeds(0, 20)
    rng = np.random.default_rng(args.seed)
    policies = {
        "ppo (deterministic)": lambda o: model.predict(o, deterministic=True)[0],
        "ppo (sampled)": lambda o: model.predict(o, deterministic=False)[0],
        # The floor for this action space: new uniform random weights at every decision.
        "uniform random actions": lambda o: rng.uniform(-1, 1, env.action_space.shape),
    }
    scores = {name: describe(np.array(score(act, cfg, test))) for name, act in policies.items()}
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "learning_curve.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["decisions", "wall_seconds", "mean_return_m2"])
        writer.writerows(curve.rows)
    summary = {
        "preset": args.preset,
        "train_seconds": train_seconds,
        "decisions": model.num_timesteps,
        "episodes": model.num_timesteps // decisions,
        "test_seeds": [int(s) for s in test],
        "scores": scores,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        rows = np.array(curve.rows)
        if len(rows):
            ax.plot(rows[:, 1] / 60, rows[:, 2])
        ax.set_xlabel("wall time, minutes")
        ax.set_ylabel("mean episode return (newly covered m²)")
        ax.set_title(f"PPO on FieldEnv ({args.preset}, {args.envs} envs)")
        fig.tight_layout()
        fig.savefig(args.out / "learning_curve.png", dpi=100)
    except ImportError:
        pass
    minutes = train_seconds / 60
    print(f"after {minutes:.1f} min ({model.num_timesteps} decisions), {len(test)} test seeds:")
    for name, st in scores.items():
        print(f"  {name}: {st['mean']:.1f} m² [{st['ci95'][0]:.1f}, {st['ci95'][1]:.1f}]")
    print(f"wrote {args.out}/")


if __name__ == "__main__":
    main()
