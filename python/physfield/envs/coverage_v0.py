"""``coverage_v0``: every agent an RL agent, as a PettingZoo ``ParallelEnv``.

Each agent commands its own velocity every ``control_interval``: ``Box(-1, 1, (2,))``
times ``max_speed`` (the vector clipped to ``max_speed``), tracked through the same Rapier
lag as every controller's commands. Each agent observes, as float32 in [−1, 1]: its
position over the area's size and its velocity over ``max_speed``; a ``patch`` × ``patch``
patch of the coverage grid around its cell (1 sensed, 0 not yet, −1 outside the area or
under an obstacle; default 7 × 7); and the offsets (over the area diagonal) of its
``neighbours`` nearest working teammates, nearest first, each with a 1 (zeros where there
are fewer). The reward is the team's newly covered m² (or, with ``evolution.fitness =
"idleness"``, its share of minus the mean idleness), shared. An agent that fails
(``agents.failures``) is terminated at that step and leaves ``agents``; at ``duration``
every agent is truncated.

``batch(n, ...)`` steps ``n`` such environments together in Rust, with arrays of shape
(n, agents, …) in and out and no Python loop over environments or agents.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv

from physfield.config import Config
from physfield.envs._stepping import episode_obstacles, episode_seeds, floats, stepper
from physfield.errors import InputError

__all__ = ["CoverageBatch", "CoverageEnv", "batch", "env", "parallel_env"]


class CoverageBatch:
    """``n`` coverage environments in lockstep (all have the same length): ``reset`` then
    ``step`` until ``done``. ``threads``: the core's threads (default: all cores)."""

    def __init__(
        self,
        n: int,
        config: Config | None = None,
        patch: int = 7,
        neighbours: int = 4,
        threads: int | None = None,
        tile: int | None = None,
    ) -> None:
        self.config, self._stepper = stepper(
            config, "agents", n, patch, neighbours, tile=tile, threads=threads
        )
        self.n, self.agents = n, self._stepper.agents
        self.observation_size = self._stepper.observation_size
        self._rng = np.random.default_rng()
        self._started = False

    def reset(self, seed: int | Sequence[int] | None = None) -> np.ndarray:
        """Starts every environment at t = 0 (seeds ``seed + i``, a list, or fresh ones);
        the observations, (n, agents, observation_size) float32."""
        if isinstance(seed, int | np.integer):
            self._rng = np.random.default_rng(int(seed))
        self._stepper.reset(episode_seeds(seed, self.n, self._rng))
        self._started = True
        return self._stepper.agent_observation()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """``actions`` (n, agents, 2) in [−1, 1] for one control interval → observations
        (n, agents, size), rewards (n,) newly covered m², working (n, agents) and whether
        the episodes are over (then ``reset``)."""
        if not self._started or self._stepper.finished:
            raise gym.error.ResetNeeded("coverage batch: call reset(); the episodes are over")
        array = floats("actions", actions, (self.n, self.agents, 2))
        rewards, observations, working = self._stepper.step_agents(array)
        return observations, rewards, working, bool(self._stepper.finished)

    @property
    def done(self) -> bool:
        return bool(self._stepper.finished)

    @property
    def core_seconds(self) -> float:
        """Seconds spent inside the core (GIL released), for overhead measurements."""
        return float(self._stepper.core_seconds)

    def covered_m2(self) -> np.ndarray:
        return self._stepper.covered_m2()

    def positions(self) -> np.ndarray:
        return self._stepper.positions()


#: ``coverage_v0.batch(n, config=None, patch=7, neighbours=4, threads=None, tile=None)``:
#: ``n`` coverage environments stepped together in Rust (``CoverageBatch``).
batch = CoverageBatch


class CoverageEnv(ParallelEnv[str, np.ndarray, np.ndarray]):
    """One coverage episode with an RL agent per UAV (PettingZoo's parallel API)."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "coverage_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: Config | None = None,
        patch: int = 7,
        neighbours: int = 4,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self._batch = CoverageBatch(1, config, patch, neighbours, threads=1)
        self.config = self._batch.config
        self.render_mode = render_mode
        self.possible_agents = [f"agent_{i}" for i in range(self._batch.agents)]
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self._rng = np.random.default_rng()
        # One space object per agent, the same one on every call, as PettingZoo asks.
        size = self._batch.observation_size
        self.observation_spaces = {
            a: gym.spaces.Box(-1.0, 1.0, (size,), dtype=np.float32) for a in self.possible_agents
        }
        self.action_spaces = {
            a: gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32) for a in self.possible_agents
        }

    def observation_space(self, agent: str) -> gym.spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gym.spaces.Box:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        episode_seed = seed if seed is not None else int(self._rng.integers(0, 2**63))
        observations = self._batch.reset([episode_seed])[0]
        self.agents = list(self.possible_agents)
        return (
            {a: observations[self._index[a]] for a in self.agents},
            {a: {} for a in self.agents},
        )

    def step(
        self, actions: dict[str, np.ndarray]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self.agents:
            raise gym.error.ResetNeeded("coverage_v0: call reset(); every agent is done")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise InputError(f"actions: {sorted(unknown)} are not live agents of {self.agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise InputError(f"actions: no action for {missing}")
        array = np.zeros((1, len(self.possible_agents), 2))
        for agent, action in actions.items():
            array[0, self._index[agent]] = floats(f"actions[{agent!r}]", action, (2,))
        observations, rewards, working, done = self._batch.step(array)
        live = self.agents
        reward = float(rewards[0])
        obs = {a: observations[0, self._index[a]] for a in live}
        terminations = {a: not bool(working[0, self._index[a]]) for a in live}
        truncations = {a: done for a in live}
        infos: dict[str, dict[str, Any]] = {a: {} for a in live}
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        return obs, {a: reward for a in live}, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from physfield.animate import render_frame

        s = self._batch._stepper
        return render_frame(
            self.config,
            generators=s.generator_positions(),
            weights=None,
            visits=s.visits()[0],
            positions=s.positions()[0],
            working=s.working()[0],
            t=s.step * self.config.episode.physics_dt,
            obstacles=episode_obstacles(s, 0),
        )

    def state(self) -> np.ndarray:
        """Every agent's observation, stacked (agents, size)."""
        return self._batch._stepper.agent_observation()[0]


def parallel_env(
    config: Config | None = None,
    patch: int = 7,
    neighbours: int = 4,
    render_mode: str | None = None,
) -> CoverageEnv:
    """The coverage environment (PettingZoo's ``parallel_env`` convention)."""
    return CoverageEnv(config, patch, neighbours, render_mode)


env = parallel_env
