"""RL environments on the Rust core (the ``rl`` extra: gymnasium, pettingzoo).

- ``FieldEnv`` (``physfield/Field-v0``): the paper's problem, one decision per field
  update; ``FieldVectorEnv`` steps many in Rust (``gymnasium.make_vec``).
- ``coverage_v0``: an RL agent per UAV (PettingZoo ``ParallelEnv``), and
  ``coverage_v0.batch(n)`` for many at once.
"""

from __future__ import annotations

import gymnasium as gym

from physfield.envs import coverage_v0
from physfield.envs.field import FieldEnv, FieldVectorEnv

__all__ = ["FieldEnv", "FieldVectorEnv", "coverage_v0"]

if "physfield/Field-v0" not in gym.registry:
    gym.register(
        id="physfield/Field-v0",
        entry_point="physfield.envs.field:FieldEnv",
        vector_entry_point="physfield.envs.field:FieldVectorEnv",
        disable_env_checker=False,
    )
