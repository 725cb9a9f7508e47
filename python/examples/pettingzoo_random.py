"""A random policy on rl_navigation through the PettingZoo ParallelEnv.

    python pettingzoo_random.py [--episodes N] [--seed S]
"""

from __future__ import annotations

import argparse

import numpy as np

from swarmsim.env import parallel_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="rl_navigation")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = parallel_env(args.scenario, seed=args.seed)
    print(f"{args.scenario}: agents {env.possible_agents}")
    print(f"observation ({len(env.obs_names)}): {env.obs_names}")
    for agent in env.possible_agents:
        env.action_space(agent).seed(args.seed + env.robot_ids[agent])

    for episode in range(args.episodes):
        observations, infos = env.reset(seed=args.seed + episode)
        returns = dict.fromkeys(env.possible_agents, 0.0)
        finished_at: dict[str, int] = {}
        steps = 0
        while env.agents:
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
            observations, rewards, terminations, truncations, infos = env.step(actions)
            steps += 1
            for agent, reward in rewards.items():
                returns[agent] += reward
                if terminations[agent]:
                    finished_at[agent] = steps
        mean = np.mean(list(returns.values()))
        print(
            f"episode {episode}: {steps} steps, mean return {mean:.2f}, "
            f"terminated early: {sorted(finished_at.items(), key=lambda kv: kv[1]) or 'none'}"
        )
    env.close()


if __name__ == "__main__":
    main()
