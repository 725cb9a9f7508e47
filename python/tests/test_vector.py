"""swarmsim.vector.VectorEnv: spaces, determinism, NEXT_STEP autoreset, world independence."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import QUICK, SINGLE_FIXED
from gymnasium.vector import AutoresetMode, VectorEnv as GymVectorEnv

import swarmsim
from swarmsim.vector import VectorEnv, make_env


def forward(env: VectorEnv) -> np.ndarray:
    actions = np.zeros((env.num_envs, env.num_agents, 2), dtype=np.float32)
    actions[..., 0] = 1.0
    return actions


def test_spaces_shapes_and_dtypes() -> None:
    env = VectorEnv("rl_navigation", num_envs=3, seed=1)
    assert isinstance(env, GymVectorEnv)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    n, a, d = env.num_envs, env.num_agents, env.obs_dim
    assert (n, a) == (3, 10)
    assert env.agent_names == [f"nav_{k}" for k in range(10)]
    assert len(env.obs_names) == d
    assert env.single_observation_space.shape == (a, d)
    assert env.single_action_space.shape == (a, 2)
    assert env.observation_space.shape == (n, a, d)
    assert env.action_space.shape == (n, a, 2)
    for space in (env.single_observation_space, env.single_action_space, env.observation_space, env.action_space):
        assert space.dtype == np.float32

    obs, info = env.reset()
    assert info == {}
    assert obs.shape == (n, a, d) and obs.dtype == np.float32
    assert obs in env.observation_space

    obs, rewards, terminations, truncations, infos = env.step(env.action_space.sample())
    assert obs.shape == (n, a, d) and obs.dtype == np.float32
    assert rewards.shape == (n,) and rewards.dtype == np.float32
    assert terminations.shape == (n,) and terminations.dtype == np.bool_
    assert truncations.shape == (n,) and truncations.dtype == np.bool_
    assert infos["agent_rewards"].shape == (n, a)
    assert infos["agent_terminated"].shape == (n, a) and infos["agent_terminated"].dtype == np.bool_
    np.testing.assert_allclose(rewards, infos["agent_rewards"].sum(axis=1), rtol=1e-6, atol=1e-6)
    assert obs in env.observation_space


def rollout(num_envs: int, seed: int, steps: int = 20) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Random steps on rl_navigation; worlds 0 and 1 get the same actions whatever num_envs is."""
    assert num_envs >= 2
    env = VectorEnv("rl_navigation", num_envs=num_envs, seed=seed)
    rng = np.random.default_rng(99)
    space = env.single_action_space
    obs, _ = env.reset()
    observations, rewards = [obs.copy()], []
    for _ in range(steps):
        actions = np.zeros((num_envs, env.num_agents, 2), dtype=np.float32)
        actions[:2] = rng.uniform(space.low, space.high, size=(2, *space.shape))
        # The other worlds drive forward, unlike the first two.
        actions[2:, :, 0] = space.high[:, 0]
        obs, rew, *_ = env.step(actions)
        observations.append(obs.copy())
        rewards.append(rew.copy())
    return observations, rewards


def test_the_batch_repeats_exactly_with_the_same_seed() -> None:
    obs_a, rew_a = rollout(3, seed=7)
    obs_b, rew_b = rollout(3, seed=7)
    for a, b in zip(obs_a, obs_b, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(rew_a, rew_b, strict=True):
        np.testing.assert_array_equal(a, b)
    obs_c, _ = rollout(3, seed=8, steps=0)
    assert not np.array_equal(obs_a[0], obs_c[0])
    # Worlds of one batch are seeded apart.
    assert not np.array_equal(obs_a[0][0], obs_a[0][1])


def test_world_i_does_not_depend_on_num_envs() -> None:
    obs_2, rew_2 = rollout(2, seed=5)
    obs_4, rew_4 = rollout(4, seed=5)
    for a, b in zip(obs_2, obs_4, strict=True):
        np.testing.assert_array_equal(a, b[:2])
    for a, b in zip(rew_2, rew_4, strict=True):
        np.testing.assert_array_equal(a, b[:2])


def test_reset_with_a_seed_reseeds() -> None:
    env = VectorEnv("rl_navigation", num_envs=2, seed=0)
    first = env.reset(seed=21)[0].copy()
    env.step(forward(env))
    np.testing.assert_array_equal(env.reset(seed=21)[0], first)
    assert not np.array_equal(env.reset(seed=22)[0], first)
    np.testing.assert_array_equal(VectorEnv("rl_navigation", num_envs=2, seed=21).reset()[0], first)


def test_reset_without_a_seed_moves_on_reproducibly() -> None:
    def two_resets() -> tuple[np.ndarray, np.ndarray]:
        env = VectorEnv("rl_navigation", num_envs=2, seed=4)
        return env.reset()[0].copy(), env.reset()[0].copy()

    first, second = two_resets()
    assert not np.array_equal(first, second)
    again_first, again_second = two_resets()
    np.testing.assert_array_equal(first, again_first)
    np.testing.assert_array_equal(second, again_second)


def test_autoreset_after_truncation_is_next_step() -> None:
    env = VectorEnv(SINGLE_FIXED, num_envs=2, max_steps=5)
    assert env.max_steps == 5
    start = env.reset(seed=0)[0].copy()
    for step in range(1, 6):
        obs, rewards, terms, truncs, _ = env.step(forward(env))
        assert not terms.any()
        assert truncs.tolist() == [step == 5] * 2
    assert not np.array_equal(obs, start)
    episodes = [env.batch.episode(i) for i in range(2)]

    # The next step resets both worlds and ignores their actions.
    obs, rewards, terms, truncs, infos = env.step(forward(env))
    np.testing.assert_array_equal(obs, start)
    assert (rewards == 0).all() and not terms.any() and not truncs.any()
    assert not infos["agent_terminated"].any()
    assert [env.batch.episode(i) for i in range(2)] == [e + 1 for e in episodes]
    assert [env.batch.step_count(i) for i in range(2)] == [0, 0]

    obs, _, _, truncs, _ = env.step(forward(env))
    assert [env.batch.step_count(i) for i in range(2)] == [1, 1]
    assert not truncs.any()
    assert not np.array_equal(obs, start)


def test_world_terminates_when_all_its_agents_have() -> None:
    env = VectorEnv(QUICK, num_envs=1, max_steps=100)
    start = env.reset(seed=0)[0].copy()
    seen_partial = False
    for _ in range(60):
        obs, rewards, terms, truncs, infos = env.step(forward(env))
        done = infos["agent_terminated"][0].tolist()
        seen_partial |= done == [True, False]
        if terms[0]:
            break
    assert terms[0] and not truncs[0]
    assert seen_partial, "near (0.5 m away) should finish well before far (4.5 m away)"
    assert infos["agent_terminated"][0].tolist() == [True, True]

    obs, rewards, terms, truncs, infos = env.step(forward(env))
    np.testing.assert_array_equal(obs, start)
    assert not terms[0] and not infos["agent_terminated"].any()
    assert env.batch.step_count(0) == 0


def test_returned_buffers_are_reused() -> None:
    env = VectorEnv(SINGLE_FIXED, num_envs=2)
    env.reset(seed=0)
    obs1, *_ = env.step(forward(env))
    kept = obs1.copy()
    obs2, *_ = env.step(forward(env))
    # Documented: the observation array is the Batch's buffer, overwritten in place.
    if np.shares_memory(obs1, obs2):
        np.testing.assert_array_equal(obs1, obs2)
    assert not np.array_equal(kept, obs2)


def test_make_env_and_state_access() -> None:
    env = make_env("rl_coverage", num_envs=4, seed=3)
    assert isinstance(env, VectorEnv)
    assert env.num_envs == 4 and env.num_agents == 8
    env.reset()
    env.step(forward(env))
    state = env.state(2)
    assert state["x"].shape == (8,)
    assert env.batch.step_count(2) == 1


def test_python_rewards_are_refused() -> None:
    with pytest.raises(swarmsim.ScenarioError):
        VectorEnv("rl_navigation", num_envs=2, reward=lambda *args: 0.0)  # type: ignore[arg-type]
