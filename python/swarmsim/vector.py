"""A Gymnasium ``VectorEnv`` over a :class:`swarmsim.Batch`: many worlds stepped in Rust.

Each sub-environment is one world of the scenario with all its ``external``
robots: observations are ``(num_agents, obs_dim)`` per world, actions
``(num_agents, 2)`` = ``(v, omega)`` per agent. Rewards are summed over a
world's agents; ``infos["agent_rewards"]`` keeps them apart.

The wrapper is thin: ``step`` is one call into the Batch plus a few whole-array
NumPy operations, with no loop over worlds. The observations, truncations and
``infos["agent_rewards"]`` are the Batch's own buffers, and
``infos["agent_terminated"]`` is this wrapper's: all are overwritten by the
next ``step`` or ``reset``, so copy what you keep.

Autoreset is Gymnasium's NEXT_STEP mode: a world whose episode ended on one
``step`` is reset by the next, which ignores its actions and returns its first
observation with reward 0 and terminated/truncated False.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from . import _core
from ._core import ScenarioError

try:
    from gymnasium.vector import AutoresetMode

    _AUTORESET: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}
except ImportError:
    # Gymnasium before 1.1 has no AutoresetMode and always means NEXT_STEP.
    _AUTORESET = {}

__all__ = ["VectorEnv", "make_env"]


class VectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` worlds of ``scenario`` as one Gymnasium vector environment.

    Spaces: ``single_observation_space`` is Box ``(num_agents, obs_dim)``
    float32, ``single_action_space`` Box ``(num_agents, 2)`` float32 (per-agent
    ``[v_min, -omega_max]`` to ``[v_max, omega_max]``); ``observation_space``
    and ``action_space`` add the leading ``num_envs`` axis.

    ``step`` returns ``(obs, rewards, terminations, truncations, infos)``:
    obs float32 ``(num_envs, num_agents, obs_dim)``; rewards float32
    ``(num_envs,)``, the sum over the world's agents; terminations bool
    ``(num_envs,)``, every agent of the world has terminated (reached its goal
    or was halted by a collision) at this step or earlier in the episode;
    truncations bool ``(num_envs,)``, the world reached ``max_steps``. infos:
    ``agent_rewards`` float32 ``(num_envs, num_agents)`` and
    ``agent_terminated`` bool ``(num_envs, num_agents)`` (agents terminated so
    far this episode).
    """

    metadata: dict[str, Any] = {"render_modes": [], **_AUTORESET}

    def __init__(
        self,
        scenario: str,
        num_envs: int,
        seed: int = 0,
        threads: int = 1,
        observation: Mapping[str, Any] | None = None,
        reward: Mapping[str, float] | None = None,
        max_steps: int | None = None,
    ) -> None:
        """Builds the Batch.

        Args:
            scenario: a shipped scenario name, a path, or TOML text.
            num_envs: worlds in the batch.
            seed: world ``i``'s episode ``e`` is seeded from ``(seed, i, e)``,
                so world ``i`` does not depend on ``num_envs``.
            threads: worker threads stepping the worlds.
            observation: observation options (see :class:`swarmsim.Batch`).
            reward: built-in reward weights (see :class:`swarmsim.Batch`).
            max_steps: episode length (default: the scenario's ``max_steps``).
        """
        if reward is not None and not isinstance(reward, Mapping):
            raise ScenarioError(
                "VectorEnv takes a dict of built-in reward weights; for a Python reward use swarmsim.env.parallel_env"
            )
        self._batch = _core.Batch(
            scenario,
            num_envs=int(num_envs),
            seed=int(seed),
            threads=int(threads),
            observation=None if observation is None else dict(observation),
            reward=None if reward is None else dict(reward),
            max_steps=None if max_steps is None else int(max_steps),
        )
        self._seed = int(seed)
        self.num_envs = int(self._batch.num_envs)
        self.num_agents = int(self._batch.num_agents)
        if self.num_agents == 0:
            raise ScenarioError("the scenario has no robot with behaviour `external`, so there are no agents")
        self.obs_dim = int(self._batch.obs_dim)
        self.obs_names: list[str] = list(self._batch.obs_names)
        self.agent_ids = np.asarray(self._batch.agent_ids).copy()
        self.agent_names: list[str] = list(self._batch.agent_names)
        self.max_steps = int(self._batch.max_steps)
        self.metadata = dict(type(self).metadata)
        self.render_mode = None

        shape = (self.num_agents, self.obs_dim)
        obs_low = np.broadcast_to(np.asarray(self._batch.obs_low, dtype=np.float32), shape)
        obs_high = np.broadcast_to(np.asarray(self._batch.obs_high, dtype=np.float32), shape)
        self.single_observation_space = spaces.Box(low=obs_low.copy(), high=obs_high.copy(), dtype=np.float32)
        self.single_action_space = spaces.Box(
            low=np.asarray(self._batch.action_low, dtype=np.float32).copy(),
            high=np.asarray(self._batch.action_high, dtype=np.float32).copy(),
            dtype=np.float32,
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        # Per-episode bookkeeping, as whole arrays (no per-world loop).
        self._agent_done = np.zeros((self.num_envs, self.num_agents), dtype=bool)
        self._ended = np.zeros(self.num_envs, dtype=bool)

    @property
    def batch(self) -> Any:
        """The underlying :class:`swarmsim.Batch` (``state(i)``, ``state_hash(i)``, ``episode(i)``, ...)."""
        return self._batch

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every world to the start of an episode; returns (obs, {}).

        With ``seed`` the batch is re-seeded and every world starts its
        episode 0; without, every world starts its next episode (the first
        reset uses the constructor's seed), so a run of resets is reproducible.
        """
        if seed is not None:
            super().reset(seed=int(seed))
        obs = self._batch.reset(None if seed is None else int(seed))
        self._agent_done[:] = False
        self._ended[:] = False
        return obs, {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every world with ``actions`` of shape ``(num_envs, num_agents, 2)``.

        Worlds that ended on the previous call are reset by this one (NEXT_STEP).
        """
        actions = np.asarray(actions)
        # The Batch takes float32 or float64; integer actions are converted, anything else is its to reject.
        if actions.dtype.kind in "biu":
            actions = actions.astype(np.float64)
        obs, agent_rewards, agent_terminated, truncated = self._batch.step(np.ascontiguousarray(actions))
        done = self._agent_done
        # Worlds that ended last call were reset by this one: their episode starts afresh.
        done[self._ended] = False
        done |= agent_terminated
        terminations = done.all(axis=1)
        np.logical_or(terminations, truncated, out=self._ended)
        rewards = agent_rewards.sum(axis=1, dtype=np.float32)
        infos = {"agent_rewards": agent_rewards, "agent_terminated": done}
        return obs, rewards, terminations, truncated, infos

    def state(self, i: int) -> dict[str, np.ndarray]:
        """World ``i``'s state table (as :attr:`swarmsim.Simulation.state`)."""
        return self._batch.state(i)

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release: the Batch is freed with the environment."""


def make_env(scenario: str, num_envs: int = 32, seed: int = 0, **kwargs: Any) -> VectorEnv:
    """Builds a :class:`VectorEnv`, in the manner of VMAS's ``make_env``.

    Args:
        scenario: a shipped scenario name (``"rl_navigation"``), a path, or TOML text.
        num_envs: worlds stepped together.
        seed: the batch seed.
        **kwargs: ``threads``, ``observation``, ``reward``, ``max_steps``.
    """
    return VectorEnv(scenario, num_envs=num_envs, seed=seed, **kwargs)
