"""Random rollout of 64 rl_navigation worlds through swarmsim.vector.VectorEnv.

    python batch_rollout.py [--num-envs 64] [--steps 1000] [--threads 1]

Prints the throughput in agent-steps per second (worlds x agents x steps / s).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmsim.vector import make_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="rl_navigation")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = make_env(args.scenario, num_envs=args.num_envs, seed=args.seed, threads=args.threads)
    rng = np.random.default_rng(args.seed)
    low, high = env.single_action_space.low, env.single_action_space.high
    # Actions are drawn ahead of time so that the timing is the simulator's.
    shape = (args.num_envs, *env.single_action_space.shape)
    actions = [rng.uniform(low, high, size=shape).astype(np.float32) for _ in range(16)]

    env.reset()
    episodes = 0
    reward_sum = 0.0
    started = time.perf_counter()
    for step in range(args.steps):
        _, rewards, terminations, truncations, _ = env.step(actions[step % len(actions)])
        reward_sum += float(rewards.sum())
        episodes += int(np.count_nonzero(terminations | truncations))
    elapsed = time.perf_counter() - started

    agent_steps = args.num_envs * env.num_agents * args.steps
    print(
        f"{args.scenario}: {args.num_envs} worlds x {env.num_agents} agents x {args.steps} steps "
        f"in {elapsed:.2f} s on {args.threads} thread(s)"
    )
    print(f"{agent_steps / elapsed:,.0f} agent-steps/s; {episodes} episodes ended; mean reward per step {reward_sum / (args.num_envs * args.steps):.3f}")
    env.close()


if __name__ == "__main__":
    main()
