"""PettingZoo and Gymnasium environments over one world of a :class:`swarmsim.Batch`.

- :func:`parallel_env` / :class:`SwarmParallelEnv`: a PettingZoo ``ParallelEnv``
  with one agent per robot whose behaviour is ``external``.
- :func:`gym_env` / :class:`SwarmGymEnv`: a Gymnasium ``Env`` for a scenario
  with exactly one such robot.

Both step a ``Batch`` of one world. The Batch resets a world on the call after
its episode ended (Gymnasium's NEXT_STEP autoreset); these environments never
make that call: once an episode is over they wait for ``reset()``.

Importing this module registers Gymnasium ids (see :func:`register_envs`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _core
from ._core import ScenarioError, SimulationError

__all__ = [
    "RewardFn",
    "SwarmGymEnv",
    "SwarmParallelEnv",
    "gym_env",
    "parallel_env",
    "register_envs",
]

#: ``reward(env, agent, state_row, prev_state_row) -> float``: a Python reward
#: that replaces the built-in one. The rows are the agent's robot's row of
#: ``Batch.state(0)`` after and before the step, as ``{column: scalar}``.
RewardFn = Callable[[Any, str, dict[str, Any], dict[str, Any]], float]


def _split_reward(reward: Mapping[str, float] | RewardFn | None) -> tuple[dict[str, float] | None, RewardFn | None]:
    """Separates built-in reward weights (for the Batch) from a Python reward function."""
    if reward is None:
        return None, None
    if isinstance(reward, Mapping):
        return dict(reward), None
    if callable(reward):
        return None, reward
    raise ScenarioError(
        f"reward must be a dict of built-in weights or a callable "
        f"reward(env, agent, state_row, prev_state_row), got {type(reward).__name__}"
    )


def _check_render_mode(render_mode: str | None, metadata: Mapping[str, Any]) -> None:
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise ScenarioError(
            f"render_mode {render_mode!r} is not supported (supported: {metadata['render_modes']}); "
            "record a swarmsim.Simulation to view a run"
        )


def _agent_names(batch: Any) -> list[str]:
    """The agents' names: the robots' names, or ``robot_<id>`` where those are missing or clash."""
    ids = [int(i) for i in np.asarray(batch.agent_ids)]
    names = [str(n) if n else f"robot_{i}" for n, i in zip(list(batch.agent_names), ids, strict=False)]
    if len(names) != len(ids) or len(set(names)) != len(names):
        names = [f"robot_{i}" for i in ids]
    return names


def _row(state: Mapping[str, np.ndarray], row: int) -> dict[str, Any]:
    """One robot's row of a state table as plain Python scalars."""
    return {key: column[row].item() for key, column in state.items()}


class _World:
    """World 0 of a one-world Batch, stepped so that its autoreset never fires.

    ``step`` refuses to run once the caller has ended the episode with
    ``end_episode`` and until ``reset`` has been called.
    """

    def __init__(
        self,
        scenario: str,
        *,
        seed: int | None,
        observation: Mapping[str, Any] | None,
        reward: Mapping[str, float] | RewardFn | None,
        max_steps: int | None,
        threads: int,
        owner: Any,
    ) -> None:
        weights, self.reward_fn = _split_reward(reward)
        # Without a seed, the Batch's own default: 0.
        self.seed = 0 if seed is None else int(seed)
        kwargs: dict[str, Any] = {"num_envs": 1, "seed": self.seed, "threads": int(threads)}
        # Left out, the Batch's own defaults apply.
        if observation is not None:
            kwargs["observation"] = dict(observation)
        if weights is not None:
            kwargs["reward"] = weights
        if max_steps is not None:
            kwargs["max_steps"] = int(max_steps)
        self.batch = _core.Batch(scenario, **kwargs)
        self.owner = owner
        self.num_agents = int(self.batch.num_agents)
        self.obs_dim = int(self.batch.obs_dim)
        self.ids = [int(i) for i in np.asarray(self.batch.agent_ids)]
        self.names = _agent_names(self.batch)
        state = self.batch.state(0)
        row_of = {int(robot): row for row, robot in enumerate(np.asarray(state["id"]))}
        self.rows = [row_of[i] for i in self.ids]
        # float64 so that no precision is lost on the way to the engine.
        self.actions = np.zeros((1, self.num_agents, 2), dtype=np.float64)
        self.needs_reset = True
        self.ever_reset = False
        self.episode: int | None = None
        self.state: dict[str, np.ndarray] | None = None

    def reset(self, seed: int | None) -> np.ndarray:
        """Resets the world: with ``seed``, to that seed's first episode; without,
        to the next episode of the current seed. Returns a fresh (num_agents, obs_dim) float32 array."""
        obs = self.batch.reset(None if seed is None else int(seed))
        self.needs_reset = False
        self.ever_reset = True
        self.episode = int(self.batch.episode(0))
        if self.reward_fn is not None:
            self.state = self.batch.state(0)
        return np.array(obs[0], dtype=np.float32, copy=True)

    def step(
        self, actions: np.ndarray, live: Sequence[int]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Steps with (num_agents, 2) actions; returns fresh copies of
        (obs (A, D) float32, rewards (A,) float64, terminated (A,) bool, truncated).

        ``live`` are the agents a Python reward function is evaluated for.
        """
        if self.needs_reset:
            if self.ever_reset:
                raise gymnasium.error.ResetNeeded("the episode is over: call reset() before step()")
            raise gymnasium.error.ResetNeeded("call reset() before the first step()")
        self.actions[0] = actions
        obs, rewards, terminated, truncated = self.batch.step(self.actions)
        if int(self.batch.episode(0)) != self.episode:
            # The Batch ended the episode on a condition this wrapper did not see.
            self.needs_reset = True
            raise SimulationError(
                "the Batch started a new episode during step(); the previous step should have ended the episode"
            )
        obs_out = np.array(obs[0], dtype=np.float32, copy=True)
        rew_out = np.array(rewards[0], dtype=np.float64, copy=True)
        term_out = np.array(terminated[0], dtype=bool, copy=True)
        trunc_out = bool(truncated[0])
        if self.reward_fn is not None:
            prev, self.state = self.state, self.batch.state(0)
            assert prev is not None
            for k in live:
                row = self.rows[k]
                rew_out[k] = float(self.reward_fn(self.owner, self.names[k], _row(self.state, row), _row(prev, row)))
        return obs_out, rew_out, term_out, trunc_out

    def end_episode(self) -> None:
        self.needs_reset = True


def _as_action(action: Any, what: str) -> np.ndarray:
    """One agent's action as a float64 (2,) array, or a ScenarioError saying what is wrong."""
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ScenarioError(f"{what}: an action must be two numbers (v, omega), got {action!r}") from e
    if array.shape != (2,):
        raise ScenarioError(f"{what}: an action must have shape (2,) = (v, omega), got shape {array.shape}")
    return array


def _observation_box(batch: Any) -> spaces.Box:
    low = np.asarray(batch.obs_low, dtype=np.float32)
    high = np.asarray(batch.obs_high, dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def _action_box(batch: Any, k: int) -> spaces.Box:
    low = np.asarray(batch.action_low, dtype=np.float32)[k]
    high = np.asarray(batch.action_high, dtype=np.float32)[k]
    return spaces.Box(low=low, high=high, dtype=np.float32)


class SwarmParallelEnv(ParallelEnv):
    """PettingZoo ParallelEnv: one agent per ``external`` robot of one world.

    Observations are float32 ``(obs_dim,)`` (``obs_names`` names the entries),
    actions ``(v, omega)``, clipped by the engine to the action box. An agent
    that terminates (reached its goal, or a collision halted it) leaves
    ``agents``; when the world truncates, every agent leaves. Agents given no
    action in ``step`` get ``(0, 0)``.
    """

    metadata = {"name": "swarmsim_parallel_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str,
        seed: int | None = None,
        observation: Mapping[str, Any] | None = None,
        reward: Mapping[str, float] | RewardFn | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        threads: int = 1,
    ) -> None:
        """See :func:`parallel_env`."""
        _check_render_mode(render_mode, self.metadata)
        self.render_mode = render_mode
        self._world = _World(
            scenario,
            seed=seed,
            observation=observation,
            reward=reward,
            max_steps=max_steps,
            threads=threads,
            owner=self,
        )
        batch = self._world.batch
        if self._world.num_agents == 0:
            raise ScenarioError("the scenario has no robot with behaviour `external`, so there are no agents")
        self.possible_agents: list[str] = list(self._world.names)
        self.agents: list[str] = []
        self.agent_name_mapping = {agent: k for k, agent in enumerate(self.possible_agents)}
        self.robot_ids = dict(zip(self.possible_agents, self._world.ids, strict=True))
        self.obs_names: list[str] = list(batch.obs_names)
        # One space object per agent, returned every time (spaces are seeded per agent).
        self.observation_spaces = {agent: _observation_box(batch) for agent in self.possible_agents}
        self.action_spaces = {agent: _action_box(batch, k) for k, agent in enumerate(self.possible_agents)}
        single = self.observation_spaces[self.possible_agents[0]]
        self.state_space = spaces.Box(
            low=np.tile(single.low, len(self.possible_agents)),
            high=np.tile(single.high, len(self.possible_agents)),
            dtype=np.float32,
        )
        self._live = np.zeros(len(self.possible_agents), dtype=bool)
        self._last_obs = np.zeros((len(self.possible_agents), self._world.obs_dim), dtype=np.float32)

    @property
    def batch(self) -> Any:
        """The underlying one-world :class:`swarmsim.Batch` (world 0)."""
        return self._world.batch

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's action space ``(v, omega)`` (the same object on every call)."""
        return self.action_spaces[agent]

    def _infos(self, agents: Sequence[str]) -> dict[str, dict[str, Any]]:
        return {agent: {"robot_id": self.robot_ids[agent]} for agent in agents}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Starts an episode; returns (observations, infos).

        With ``seed`` the episode is seeded by it. Without, the first reset uses
        the constructor's seed and later ones a seed drawn from a generator
        seeded by the last explicit seed, so every episode differs and a run
        of resets is reproducible.
        """
        obs = self._world.reset(seed)
        self._last_obs = obs
        self._live[:] = True
        self.agents = list(self.possible_agents)
        observations = {agent: obs[k].copy() for k, agent in enumerate(self.possible_agents)}
        return observations, self._infos(self.agents)

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Steps every live agent at once; returns (observations, rewards, terminations, truncations, infos).

        The dicts hold the agents that were live before the step. Once no agent
        is left the episode is over: ``step`` returns empty dicts until ``reset``.
        """
        if not self.agents:
            if not self._world.ever_reset:
                raise gymnasium.error.ResetNeeded("call reset() before the first step()")
            return {}, {}, {}, {}, {}
        commands = np.zeros((len(self.possible_agents), 2), dtype=np.float64)
        for agent, action in actions.items():
            k = self.agent_name_mapping.get(agent)
            if k is None:
                raise ScenarioError(f"unknown agent {agent!r}; the agents are {self.possible_agents}")
            # Actions for agents that have already left are ignored, as PettingZoo allows.
            if self._live[k]:
                commands[k] = _as_action(action, f"action of {agent!r}")
        live = np.flatnonzero(self._live)
        obs, rewards, terminated, truncated = self._world.step(commands, live)
        self._last_obs = obs
        stepped = [self.possible_agents[k] for k in live]
        observations = {self.possible_agents[k]: obs[k].copy() for k in live}
        reward_dict = {self.possible_agents[k]: float(rewards[k]) for k in live}
        terminations = {self.possible_agents[k]: bool(terminated[k]) for k in live}
        truncations = dict.fromkeys(stepped, truncated)
        self._live &= ~terminated
        if truncated:
            self._live[:] = False
        self.agents = [agent for k, agent in enumerate(self.possible_agents) if self._live[k]]
        if not self.agents:
            self._world.end_episode()
        return observations, reward_dict, terminations, truncations, self._infos(stepped)

    def state(self) -> np.ndarray:
        """The global state: every agent's last observation, concatenated in ``possible_agents`` order."""
        return self._last_obs.reshape(-1).copy()

    def render(self) -> None:
        """Draws nothing: record a :class:`swarmsim.Simulation` to view a run."""
        gymnasium.logger.warn("swarmsim environments do not render; record a swarmsim.Simulation to view a run")

    def close(self) -> None:
        """Nothing to release: the Batch is freed with the environment."""


def parallel_env(
    scenario: str,
    seed: int | None = None,
    observation: Mapping[str, Any] | None = None,
    reward: Mapping[str, float] | RewardFn | None = None,
    max_steps: int | None = None,
    render_mode: str | None = None,
    **kwargs: Any,
) -> SwarmParallelEnv:
    """A PettingZoo ParallelEnv over ``scenario``, one agent per ``external`` robot.

    Args:
        scenario: a shipped scenario name (``"rl_navigation"``), a path, or TOML text.
        seed: the seed of the first episode (``None``: 0). ``reset(seed=s)``
            starts the episode seeded by ``s``; ``reset()`` the next one of a
            reproducible sequence (see :meth:`SwarmParallelEnv.reset`).
        observation: observation options for the Batch (``velocity``, ``goal``,
            ``sonar``, ``k_robots``, ``k_obstacles``, ``radius``).
        reward: a dict of built-in reward weights (``progress``, ``collision``,
            ``arrival``, ``time``), or a callable
            ``reward(env, agent, state_row, prev_state_row) -> float`` that
            replaces the built-in reward.
        max_steps: the episode length (default: the scenario's ``max_steps``).
        render_mode: must be ``None``; nothing is rendered.
        **kwargs: ``threads`` (worker threads of the Batch, default 1).
    """
    return SwarmParallelEnv(
        scenario,
        seed=seed,
        observation=observation,
        reward=reward,
        max_steps=max_steps,
        render_mode=render_mode,
        **kwargs,
    )


class SwarmGymEnv(gymnasium.Env):
    """Gymnasium Env for a scenario with exactly one ``external`` robot.

    ``terminated``: the robot reached its goal or a collision halted it;
    ``truncated``: the world reached ``max_steps``. Observations are float32
    ``(obs_dim,)``; actions ``(v, omega)``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str,
        seed: int | None = None,
        observation: Mapping[str, Any] | None = None,
        reward: Mapping[str, float] | RewardFn | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        threads: int = 1,
    ) -> None:
        """See :func:`gym_env`."""
        _check_render_mode(render_mode, self.metadata)
        self.render_mode = render_mode
        self._world = _World(
            scenario,
            seed=seed,
            observation=observation,
            reward=reward,
            max_steps=max_steps,
            threads=threads,
            owner=self,
        )
        count = self._world.num_agents
        if count != 1:
            raise ScenarioError(
                f"SwarmGymEnv needs exactly one robot with behaviour `external`; this scenario has {count}. "
                "Use swarmsim.env.parallel_env or swarmsim.vector.VectorEnv for several"
            )
        batch = self._world.batch
        self.agent: str = self._world.names[0]
        self.robot_id: int = self._world.ids[0]
        self.obs_names: list[str] = list(batch.obs_names)
        self.observation_space = _observation_box(batch)
        self.action_space = _action_box(batch, 0)

    @property
    def batch(self) -> Any:
        """The underlying one-world :class:`swarmsim.Batch` (world 0)."""
        return self._world.batch

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; returns (observation, info). Seeds as :meth:`SwarmParallelEnv.reset`."""
        # Gymnasium's own generator is seeded by explicit seeds, and by the constructor's on the first reset.
        first = not self._world.ever_reset
        super().reset(seed=self._world.seed if seed is None and first else seed)
        obs = self._world.reset(seed)
        return obs[0], {"robot_id": self.robot_id}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Applies ``(v, omega)`` for one step; returns (obs, reward, terminated, truncated, info)."""
        command = _as_action(action, "action")
        obs, rewards, terminated, truncated = self._world.step(command[None, :], (0,))
        done = bool(terminated[0])
        if done or truncated:
            self._world.end_episode()
        return obs[0], float(rewards[0]), done, truncated, {"robot_id": self.robot_id}

    def render(self) -> None:
        """Draws nothing: record a :class:`swarmsim.Simulation` to view a run."""
        gymnasium.logger.warn("swarmsim environments do not render; record a swarmsim.Simulation to view a run")


def gym_env(
    scenario: str,
    seed: int | None = None,
    observation: Mapping[str, Any] | None = None,
    reward: Mapping[str, float] | RewardFn | None = None,
    max_steps: int | None = None,
    render_mode: str | None = None,
    **kwargs: Any,
) -> SwarmGymEnv:
    """A Gymnasium Env over ``scenario``, which must have exactly one ``external`` robot.

    The arguments are those of :func:`parallel_env`; ``reward``'s callable gets
    this env and the robot's name.
    """
    return SwarmGymEnv(
        scenario,
        seed=seed,
        observation=observation,
        reward=reward,
        max_steps=max_steps,
        render_mode=render_mode,
        **kwargs,
    )


#: Gymnasium ids: single-robot envs for ``gymnasium.make``, multi-agent worlds
#: as ``swarmsim.vector.VectorEnv`` for ``gymnasium.make_vec``.
GYM_IDS: dict[str, tuple[str, str]] = {
    "swarmsim/Single-v0": ("single", "rl_single"),
    "swarmsim/Navigate-v0": ("vector", "rl_navigation"),
    "swarmsim/Formation-v0": ("vector", "rl_formation"),
    "swarmsim/Coverage-v0": ("vector", "rl_coverage"),
}


def register_envs() -> None:
    """Registers :data:`GYM_IDS` with Gymnasium (ids already registered are left alone).

    Registration only records entry points; no scenario is loaded until
    ``gymnasium.make`` / ``gymnasium.make_vec``.
    """
    for env_id, (kind, scenario) in GYM_IDS.items():
        if env_id in gymnasium.registry:
            continue
        if kind == "single":
            gymnasium.register(id=env_id, entry_point="swarmsim.env:SwarmGymEnv", kwargs={"scenario": scenario})
        else:
            gymnasium.register(id=env_id, vector_entry_point="swarmsim.vector:VectorEnv", kwargs={"scenario": scenario})


register_envs()
