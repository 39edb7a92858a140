"""``physfield/Field-v0``: the paper's problem as a Gymnasium environment.

Every ``field_update_interval`` the agent (an RL policy) sets all interior generator
weights: the action is ``Box(-1, 1, (G,))``, scaled to ±100. Between decisions the team
follows the field as the paper says (gradient, Coulomb repulsion, noise, Rapier lag). The
observation is ``Box`` (4, cells_x, cells_y), float32: coverage (1 sensed), agents (working
agents whose centre lies in the cell), the current weight of the generator nearest each
cell (/100) and obstacles (1 where nothing can be covered). The reward is the newly covered
m², or with ``evolution.fitness = "idleness"`` each decision's share of minus the mean
idleness (the rewards add up to the episode's score either way). The episode is truncated
at ``duration``; it never terminates earlier.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from physfield.config import Config
from physfield.envs._stepping import episode_obstacles, episode_seeds, floats, stepper

__all__ = ["FieldEnv", "FieldVectorEnv"]


def _spaces(cfg: Config, cells: tuple[int, int], generators: int) -> tuple[gym.Space, gym.Space]:
    high = np.ones((4, *cells), dtype=np.float32)
    high[1] = cfg.agents.count
    low = np.zeros_like(high)
    low[2] = -1.0
    observation = gym.spaces.Box(low, high, dtype=np.float32)
    action = gym.spaces.Box(-1.0, 1.0, (generators,), dtype=np.float32)
    return observation, action


class FieldEnv(gym.Env[np.ndarray, np.ndarray]):
    """One episode of ``config`` (default: the built-in defaults, the paper's 120 s).

    ``reset(seed=s)`` starts the episode ``physfield.simulate(config, genome, seed=s)``
    would run; fed that genome's decisions (``genome_weights`` then ``step_weights``) it
    reproduces that episode bit for bit."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: Config | None = None, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.config, self._stepper = stepper(config, "field", 1, threads=1)
        self.render_mode = render_mode
        self.observation_space, self.action_space = _spaces(
            self.config, self._stepper.cells, self._stepper.generators
        )
        self.episode_seed: int | None = None  # None until the first reset

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.episode_seed = int(episode_seeds(seed, 1, self.np_random)[0])
        self._stepper.reset(np.array([self.episode_seed], dtype=np.uint64))
        return self._stepper.field_observation()[0], self._info()

    def _info(self) -> dict[str, Any]:
        return {
            "covered_m2": float(self._stepper.covered_m2()[0]),
            "t": self._stepper.step * self.config.episode.physics_dt,
            "seed": self.episode_seed,
        }

    def _advance(
        self, values: np.ndarray, scale: float, name: str
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.episode_seed is None or self._stepper.finished:
            raise gym.error.ResetNeeded("FieldEnv: call reset() before step(); the episode is over")
        array = floats(name, values, self.action_space.shape)
        rewards, observation = self._stepper.step_field(array[None], scale, name)
        return observation[0], float(rewards[0]), False, self._stepper.finished, self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Sets the weights to 100 × ``action`` and runs one field update interval."""
        return self._advance(action, 100.0, "action")

    def step_weights(
        self, weights: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """``step`` with the weights themselves, in [−100, 100] (no scaling, so a genome's
        decisions are taken to the bit)."""
        return self._advance(weights, 1.0, "weights")

    def genome_weights(self, genome: np.ndarray) -> np.ndarray:
        """The weights the genome's network would set now (G,): its decision."""
        return self._stepper.policy_weights(floats("genome", genome, (len(genome),)))[0]

    def positions(self) -> np.ndarray:
        """Agent centres now, (agents, 2)."""
        return self._stepper.positions()[0]

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        from physfield.animate import render_frame

        return render_frame(
            self.config,
            generators=self._stepper.generator_positions(),
            weights=self._stepper.weights()[0],
            visits=self._stepper.visits()[0],
            positions=self._stepper.positions()[0],
            working=self._stepper.working()[0],
            t=self._stepper.step * self.config.episode.physics_dt,
            obstacles=episode_obstacles(self._stepper, 0),
        )


class FieldVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """``num_envs`` ``FieldEnv`` episodes stepped together in Rust, over ``threads``
    threads (default: all cores), GIL released; ``gymnasium.make_vec("physfield/Field-v0",
    num_envs, vectorization_mode="vector_entry_point", config=...)`` builds one.

    Every sub-environment has the same length, so all end at the same step; autoreset
    follows Gymnasium's next-step mode: the step after the end resets all of them (its
    actions are ignored, its rewards 0)."""

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 8,
        config: Config | None = None,
        threads: int | None = None,
        tile: int | None = None,
    ) -> None:
        self.config, self._stepper = stepper(config, "field", num_envs, tile=tile, threads=threads)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces(
            self.config, self._stepper.cells, self._stepper.generators
        )
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._started = False

    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(
                int(seed) if isinstance(seed, int | np.integer) else int(np.asarray(seed)[0])
            )
        self._stepper.reset(episode_seeds(seed, self.num_envs, self.np_random))
        self._started = True
        return self._stepper.field_observation(), self._infos()

    def _infos(self) -> dict[str, Any]:
        return {"covered_m2": self._stepper.covered_m2()}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise gym.error.ResetNeeded("FieldVectorEnv: call reset() before step()")
        n = self.num_envs
        if self._stepper.finished:  # the step after the end: Gymnasium's next-step autoreset
            self._stepper.reset(episode_seeds(None, n, self.np_random))
            false = np.zeros(n, dtype=bool)
            return self._stepper.field_observation(), np.zeros(n), false, false, self._infos()
        array = floats("actions", actions, self.action_space.shape)
        rewards, observation = self._stepper.step_field(array, 100.0, "actions")
        truncated = np.full(n, self._stepper.finished)
        return observation, rewards, np.zeros(n, dtype=bool), truncated, self._infos()
