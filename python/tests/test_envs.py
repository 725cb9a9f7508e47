"""swarmsim.env: the PettingZoo ParallelEnv and the Gymnasium Env."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from conftest import QUICK, SINGLE_FIXED
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import swarmsim
from swarmsim.env import SwarmGymEnv, SwarmParallelEnv, gym_env, parallel_env

RL_SCENARIOS = {
    "rl_navigation": [f"nav_{k}" for k in range(10)],
    "rl_formation": [f"hex_{k}" for k in range(6)],
    "rl_coverage": [f"cov_{k}" for k in range(8)],
}

FORWARD = np.array([1.0, 0.0], dtype=np.float32)
STOP = np.array([0.0, 0.0], dtype=np.float32)


def random_actions(env: SwarmParallelEnv, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        agent: rng.uniform(env.action_space(agent).low, env.action_space(agent).high).astype(np.float32)
        for agent in env.agents
    }


def test_import_swarmsim_needs_neither_gymnasium_nor_pettingzoo() -> None:
    code = (
        "import sys, swarmsim\n"
        "assert isinstance(swarmsim.__version__, str)\n"
        "assert 'gymnasium' not in sys.modules and 'pettingzoo' not in sys.modules, 'eager import'\n"
        "assert swarmsim.env.parallel_env and swarmsim.vector.VectorEnv\n"
        "assert 'gymnasium' in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr


# ---------------------------------------------------------------- PettingZoo


@pytest.mark.parametrize("scenario", sorted(RL_SCENARIOS))
def test_parallel_api(scenario: str) -> None:
    env = parallel_env(scenario, seed=1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=100)
    complaints = [str(w.message) for w in caught if "pettingzoo" in w.filename]
    assert not complaints, complaints


@pytest.mark.parametrize("scenario", sorted(RL_SCENARIOS))
def test_agents_are_the_external_robots_by_name(scenario: str) -> None:
    env = parallel_env(scenario)
    assert env.possible_agents == RL_SCENARIOS[scenario]
    assert env.metadata["name"] == "swarmsim_parallel_v0"
    ids = [env.robot_ids[a] for a in env.possible_agents]
    np.testing.assert_array_equal(ids, env.batch.agent_ids)
    observations, infos = env.reset(seed=0)
    assert env.agents == env.possible_agents
    assert list(observations) == env.possible_agents
    for agent in env.possible_agents:
        space = env.observation_space(agent)
        assert space.shape == (env.batch.obs_dim,) and space.dtype == np.float32
        assert observations[agent].dtype == np.float32
        assert observations[agent] in space
        action = env.action_space(agent)
        assert action.shape == (2,) and action.dtype == np.float32
        assert action.high[1] > 0 and action.low[1] == -action.high[1]
        assert infos[agent]["robot_id"] == env.robot_ids[agent]
    assert len(env.obs_names) == env.batch.obs_dim
    assert env.state().shape == (len(env.possible_agents) * env.batch.obs_dim,)


def test_terminated_agents_leave_and_the_episode_waits_for_reset() -> None:
    env = parallel_env(QUICK)
    first, infos = env.reset(seed=0)
    assert env.agents == ["near", "far"]
    assert infos == {"near": {"robot_id": 0}, "far": {"robot_id": 1}}

    steps = 0
    while "near" in env.agents:
        obs, rewards, terms, truncs, infos = env.step({"near": FORWARD})
        steps += 1
        assert set(obs) == set(rewards) == set(terms) == set(truncs) == set(infos) == {"near", "far"}
        assert steps <= 8, "near should reach its goal 0.5 m ahead within about 5 steps at 1 m/s"
    assert terms == {"near": True, "far": False}
    assert truncs == {"near": False, "far": False}
    assert rewards["near"] > rewards["far"]
    assert env.agents == ["far"]

    # The departed agent's action is ignored; far stays on until max_steps = 30.
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step({"near": FORWARD, "far": STOP})
        steps += 1
        assert set(obs) == {"far"}
    assert steps == 30
    assert truncs == {"far": True} and terms == {"far": False}

    # Stepping an ended episode must not touch the Batch (whose next step would autoreset).
    episode, count = env.batch.episode(0), env.batch.step_count(0)
    assert env.step({}) == ({}, {}, {}, {}, {})
    assert (env.batch.episode(0), env.batch.step_count(0)) == (episode, count)

    again, _ = env.reset(seed=0)
    assert env.agents == ["near", "far"]
    for agent in env.agents:
        np.testing.assert_array_equal(again[agent], first[agent])


def test_observations_are_copies() -> None:
    env = parallel_env(QUICK)
    obs0, _ = env.reset(seed=0)
    kept = {a: o.copy() for a, o in obs0.items()}
    obs1, *_ = env.step({"near": FORWARD, "far": FORWARD})
    for agent in kept:
        np.testing.assert_array_equal(obs0[agent], kept[agent])
        assert not np.shares_memory(obs0[agent], obs1[agent])
    assert not np.array_equal(obs1["near"], obs0["near"])


def test_bad_actions_raise_scenario_errors() -> None:
    env = parallel_env(QUICK)
    env.reset(seed=0)
    with pytest.raises(swarmsim.ScenarioError, match="nobody"):
        env.step({"nobody": FORWARD})
    with pytest.raises(swarmsim.ScenarioError, match="shape"):
        env.step({"near": np.zeros(3)})
    with pytest.raises(swarmsim.ScenarioError):
        env.step({"near": np.array([np.nan, 0.0])})


def test_step_before_reset_is_refused() -> None:
    env = parallel_env(QUICK)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step({})


def rollout(scenario: str, seed: int, steps: int = 50) -> tuple[list[dict[str, np.ndarray]], list[dict[str, float]]]:
    env = parallel_env(scenario)
    rng = np.random.default_rng(2024)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        if not env.agents:
            break
        obs, rew, *_ = env.step(random_actions(env, rng))
        observations.append(obs)
        rewards.append(rew)
    return observations, rewards


def test_parallel_env_is_deterministic_per_seed() -> None:
    obs_a, rew_a = rollout("rl_navigation", seed=3)
    obs_b, rew_b = rollout("rl_navigation", seed=3)
    assert len(obs_a) == len(obs_b) == 51
    for a, b in zip(obs_a, obs_b, strict=True):
        assert a.keys() == b.keys()
        for agent in a:
            np.testing.assert_array_equal(a[agent], b[agent])
    assert rew_a == rew_b

    obs_c, _ = rollout("rl_navigation", seed=4, steps=0)
    assert any(not np.array_equal(obs_a[0][agent], obs_c[0][agent]) for agent in obs_a[0])


def test_constructor_seed_is_the_first_reset_seed() -> None:
    by_constructor, _ = parallel_env("rl_navigation", seed=11).reset()
    by_reset, _ = parallel_env("rl_navigation").reset(seed=11)
    for agent in by_reset:
        np.testing.assert_array_equal(by_constructor[agent], by_reset[agent])


def test_reset_without_a_seed_starts_a_new_reproducible_episode() -> None:
    env = parallel_env("rl_navigation")
    first, _ = env.reset(seed=3)
    second, _ = env.reset()
    assert any(not np.array_equal(first[a], second[a]) for a in first)
    again_first, _ = env.reset(seed=3)
    again_second, _ = env.reset()
    for agent in first:
        np.testing.assert_array_equal(first[agent], again_first[agent])
        np.testing.assert_array_equal(second[agent], again_second[agent])


def test_python_reward_replaces_the_built_in_one() -> None:
    calls: list[tuple[object, str]] = []

    def progress(env: object, agent: str, row: dict, prev: dict) -> float:
        calls.append((env, agent))
        assert row["id"] == prev["id"]
        return prev["distance_to_goal"] - row["distance_to_goal"]

    env = parallel_env(QUICK, reward=progress)
    env.reset(seed=0)
    _, rewards, *_ = env.step({"near": FORWARD, "far": STOP})
    # 1 m/s for one 0.1 s step (no accel limit): 0.1 m nearer.
    assert rewards["near"] == pytest.approx(0.1, abs=1e-6)
    assert rewards["far"] == 0.0
    assert sorted(agent for _, agent in calls) == ["far", "near"]
    assert all(e is env for e, _ in calls)

    while "near" in env.agents:
        env.step({"near": FORWARD})
    calls.clear()
    env.step({"far": STOP})
    assert [agent for _, agent in calls] == ["far"]


def test_reward_weights_go_to_the_batch() -> None:
    silent = parallel_env("rl_navigation", reward={"progress": 0.0, "collision": 0.0, "arrival": 0.0, "time": 0.0})
    timed = parallel_env("rl_navigation", reward={"progress": 0.0, "collision": 0.0, "arrival": 0.0, "time": -1.0})
    rng = np.random.default_rng(5)
    for env in (silent, timed):
        env.reset(seed=2)
    for _ in range(10):
        actions = random_actions(silent, rng)
        _, r_silent, *_ = silent.step(actions)
        _, r_timed, *_ = timed.step(actions)
        assert set(r_silent.values()) == {0.0}
        assert len(set(r_timed.values())) == 1 and next(iter(r_timed.values())) < 0.0


def test_observation_options_go_to_the_batch() -> None:
    plain = parallel_env("rl_navigation")
    richer = parallel_env("rl_navigation", observation={"k_robots": 2, "k_obstacles": 2})
    assert richer.batch.obs_dim > plain.batch.obs_dim
    agent = richer.possible_agents[0]
    assert richer.observation_space(agent).shape == (richer.batch.obs_dim,)
    obs, _ = richer.reset(seed=0)
    assert obs[agent].shape == (richer.batch.obs_dim,)


def test_out_of_box_actions_are_clipped_by_the_engine() -> None:
    env = parallel_env(QUICK)
    env.reset(seed=0)
    for _ in range(3):
        env.step({"near": np.array([50.0, -50.0]), "far": np.array([50.0, 50.0])})
    state = env.batch.state(0)
    assert (np.abs(state["v"]) <= state["v_max"] + 1e-9).all()
    assert (np.abs(state["omega"]) <= state["omega_max"] + 1e-9).all()


# ---------------------------------------------------------------- Gymnasium

CHECK_ENV_FAILURES = (
    "not within the observation space",
    "dtype",
    "share an object",
    "signal to be a boolean",
    "must be a float",
    "NaN",
)


@pytest.mark.parametrize("scenario", ["rl_single", SINGLE_FIXED], ids=["rl_single", "inline"])
def test_gym_check_env(scenario: str) -> None:
    env = gym_env(scenario, seed=0)
    assert isinstance(env, SwarmGymEnv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    complaints = [str(w.message) for w in caught if any(f in str(w.message) for f in CHECK_ENV_FAILURES)]
    assert not complaints, complaints
    assert env.observation_space.dtype == np.float32 and env.action_space.shape == (2,)


def test_gym_reset_is_seeded() -> None:
    env = gym_env("rl_single")
    o1, info = env.reset(seed=123)
    assert info == {"robot_id": env.robot_id}
    o2, _ = env.reset(seed=123)
    np.testing.assert_array_equal(o1, o2)
    o3, _ = env.reset(seed=124)
    assert not np.array_equal(o1, o3)
    o4, _ = gym_env("rl_single", seed=123).reset()
    np.testing.assert_array_equal(o1, o4)


def test_gym_episode_terminates_at_the_goal_then_needs_reset() -> None:
    env = gym_env(SINGLE_FIXED)
    obs, _ = env.reset(seed=0)
    total = 0.0
    for step in range(1, 61):
        obs, reward, terminated, truncated, info = env.step(FORWARD)
        total += reward
        assert type(terminated) is bool and type(truncated) is bool and type(reward) is float
        if terminated or truncated:
            break
    # 4 m at 1 m/s, stopping within 0.2 m: about 38 steps of 0.1 s.
    assert terminated and not truncated
    assert 30 <= step <= 45
    assert total > 0.0
    assert obs in env.observation_space
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(FORWARD)
    env.reset()
    env.step(FORWARD)


def test_gym_episode_truncates_at_max_steps() -> None:
    env = gym_env(SINGLE_FIXED, max_steps=12)
    env.reset(seed=0)
    flags = [env.step(STOP)[2:4] for _ in range(12)]
    assert flags[:-1] == [(False, False)] * 11
    assert flags[-1] == (False, True)


def test_gym_env_needs_exactly_one_external_robot() -> None:
    with pytest.raises(swarmsim.ScenarioError, match="10"):
        gym_env("rl_navigation")
    with pytest.raises(ValueError, match="2"):
        gym_env(QUICK)


def test_registered_gym_ids() -> None:
    env = gymnasium.make("swarmsim/Single-v0")
    assert isinstance(env.unwrapped, SwarmGymEnv)
    obs, _ = env.reset(seed=0)
    assert obs in env.observation_space
    env.step(env.action_space.sample())
    env.close()

    vec = gymnasium.make_vec("swarmsim/Navigate-v0", num_envs=2)
    assert isinstance(vec.unwrapped, swarmsim.vector.VectorEnv)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, 10, vec.unwrapped.obs_dim)
    vec.close()
