"""fmu_sac: any FMU as a gymnasium environment, and fmu-sac's policy runtime, from Rust.

- ``FmuEnv(path, binding=None)``: one FMU instance as a ``gymnasium.Env`` (fmu-env in Rust,
  stepped in the calling thread). Actions are FMU input values (the binding's ranges), float32.
- ``VectorEnv(path, num_envs, binding=None)``: ``num_envs`` instances, each on its own Rust
  thread, stepped together with the GIL released; gymnasium 1.x next-step autoreset.
- ``Policy(path)``: a policy file (``trainer export``) run by policy-runtime: the bits of
  ``trainer eval`` and of the C ABI.
- ``FmuError``: what the Rust side refuses (a bad FMU, binding, policy file or action), with the
  one-line message ``trainer`` prints.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence, Union

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv as _GymVectorEnv
from gymnasium.vector.utils import batch_space

from . import _native
from ._native import FmuError

__all__ = ["FmuEnv", "VectorEnv", "Policy", "FmuError"]

#: The largest seed an FMU episode takes (fmu-env's seeds are u64; drawn seeds stay below 2**63).
_SEED_LIMIT = 2**63


def _spaces(spec: dict) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """Observation space (unbounded, float32) and action space (the FMU input ranges, float32)."""
    observations = gym.spaces.Box(
        -np.inf, np.inf, shape=(len(spec["observation_names"]),), dtype=np.float32
    )
    low = np.asarray(spec["action_low"], dtype=np.float32)
    high = np.asarray(spec["action_high"], dtype=np.float32)
    return observations, gym.spaces.Box(low, high, dtype=np.float32)


def _episode_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, _SEED_LIMIT, dtype=np.uint64))


def _inputs(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as contiguous float64 FMU inputs of ``shape``, or a ValueError saying why not."""
    inputs = np.ascontiguousarray(action, dtype=np.float64)
    if inputs.shape != shape:
        raise ValueError(f"the action has shape {inputs.shape}, the environment takes {shape}")
    return inputs


class FmuEnv(gym.Env):
    """One FMU instance as a gymnasium environment.

    ``reset(seed=s)`` starts the FMU's episode with seed ``s`` (its seed parameter, as
    ``trainer`` does); without a seed, the next episode seed is drawn from ``self.np_random``.
    ``step(action)`` sets the action (FMU units, see ``action_space``) and advances one
    communication step. ``truncated`` comes at the episode length of the binding or the FMU's
    DefaultExperiment. ``info`` is empty. ``close()`` frees the FMU.
    """

    metadata = {"render_modes": []}

    def __init__(self, path: str, binding: Optional[str] = None):
        self._env = _native.Env(str(path), None if binding is None else str(binding))
        self.spec_dict = self._env.spec()
        self.observation_space, self.action_space = _spaces(self.spec_dict)
        self._action_shape = self.action_space.shape

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else _episode_seed(self.np_random)
        return self._env.reset(int(episode_seed)), {}

    def step(self, action):
        observation, reward, terminated, truncated = self._env.step(
            _inputs(action, self._action_shape)
        )
        return observation, float(reward), bool(terminated), bool(truncated), {}

    def solver_stats(self):
        """Model Exchange only (else None): the ODE solver's counters since loading (steps,
        derivative_calls, state_events, time_events, step_events) and last_event_time."""
        return self._env.solver_stats()

    def close(self):
        self._env.close()


class VectorEnv(_GymVectorEnv):
    """``num_envs`` FMU instances, stepped together on Rust threads with the GIL released.

    Autoreset: gymnasium 1.x's next-step mode (``metadata["autoreset_mode"]``): the step after an
    instance's episode ended resets it (its action is ignored) and returns its first
    observation with reward 0 and both flags false. ``reset(seed=s)`` seeds instance i's episode
    with ``s + i`` (a list gives each its own); later episodes draw their seeds from
    ``self.np_random``. A failed FMU step (an FMI error or a non-finite output) re-creates that
    instance: the step comes back truncated, with ``info["failure"][i]`` saying why.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, path: str, num_envs: int, binding: Optional[str] = None):
        self._env = _native.VecEnv(str(path), int(num_envs), None if binding is None else str(binding))
        self.num_envs = int(num_envs)
        self.spec_dict = self._env.spec()
        self.single_observation_space, self.single_action_space = _spaces(self.spec_dict)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._ended = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed: Union[int, Sequence[int], None] = None, options: Optional[dict] = None):
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"{len(seed)} seeds for {self.num_envs} environments")
            super().reset(seed=int(seed[0]))
            seeds = [int(s) for s in seed]
        else:
            super().reset(seed=seed)
            first = seed if seed is not None else _episode_seed(self.np_random)
            seeds = [int(first) + i for i in range(self.num_envs)]
        self._ended[:] = False
        return self._env.reset(seeds), {}

    def step(self, actions):
        inputs = _inputs(actions, (self.num_envs,) + self.single_action_space.shape)
        seeds = [_episode_seed(self.np_random) if ended else None for ended in self._ended]
        observations, rewards, terminated, truncated, failures = self._env.step(inputs, seeds)
        self._ended = terminated | truncated
        info = {"failure": failures} if any(f is not None for f in failures) else {}
        return observations, rewards, terminated, truncated, info

    def close_extras(self, **kwargs):
        self._env.close()


class Policy:
    """A policy file run by policy-runtime: ``act(obs)`` gives actions in FMU units, float32,
    bit for bit as ``trainer eval`` and the C ABI compute them."""

    def __init__(self, path: str):
        self._policy = _native.Policy(str(path))

    observation_size = property(lambda self: self._policy.observation_size, doc="Observations read.")
    action_size = property(lambda self: self._policy.action_size, doc="Actions given.")
    observation_names = property(lambda self: self._policy.observation_names, doc="FMU variables read, if named.")
    action_names = property(lambda self: self._policy.action_names, doc="FMU inputs set, if named.")
    action_ranges = property(lambda self: self._policy.action_ranges, doc="(low, high) per action.")

    def act(self, observation) -> np.ndarray:
        """Actions for one observation (1-D) or a batch (2-D, one row each), float32."""
        values = np.asarray(observation)
        if values.dtype.kind != "f":
            raise ValueError(f"observations must be floating point, got dtype {values.dtype}")
        values = np.ascontiguousarray(values, dtype=np.float32)
        if values.ndim not in (1, 2) or values.shape[-1] != self.observation_size:
            raise ValueError(
                f"observations of shape {values.shape}: the policy takes "
                f"({self.observation_size},) or (n, {self.observation_size})"
            )
        if values.ndim == 1:
            return self._policy.act(values)
        return self._policy.act_batch(values)
