"""Agent-steps per second of `swarmsim.vector.VectorEnv`, observations included,
optionally side by side with VMAS's `navigation` (run in its own virtualenv).

    python python/benchmarks/vector_throughput.py --num-envs 1000 --threads 2
    python python/benchmarks/vector_throughput.py --vmas-python /tmp/vmas-venv/bin/python

Random actions are drawn before timing, so the figure is the environment's
alone. One JSON line per measurement.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import time

import numpy as np

import swarmsim.vector


def measure(scenario: str, num_envs: int, threads: int, steps: int, warmup: int, observation: dict) -> dict:
    env = swarmsim.vector.VectorEnv(scenario, num_envs=num_envs, seed=0, threads=threads, observation=observation)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = env.single_action_space.low, env.single_action_space.high
    actions = [rng.uniform(low, high, size=(num_envs, *low.shape)) for _ in range(8)]
    for i in range(warmup):
        env.step(actions[i % 8])
    started = time.perf_counter()
    for i in range(steps):
        env.step(actions[i % 8])
    seconds = time.perf_counter() - started
    return {
        "sim": "swarmsim",
        "scenario": scenario,
        "num_envs": num_envs,
        "n_agents": env.num_agents,
        "obs_dim": env.obs_dim,
        "threads": threads,
        "steps": steps,
        "seconds": seconds,
        "agent_steps_per_s": num_envs * env.num_agents * steps / seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="rl_navigation")
    parser.add_argument("--num-envs", type=int, default=1000)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--k", type=int, default=3, help="nearest robots and obstacles observed")
    parser.add_argument("--vmas-python", help="a Python with vmas installed: runs vmas_navigation.py beside")
    args = parser.parse_args()
    observation = {"k_robots": args.k, "k_obstacles": args.k}
    for threads in args.threads:
        print(json.dumps(measure(args.scenario, args.num_envs, threads, args.steps, args.warmup, observation)), flush=True)
        if args.vmas_python:
            script = pathlib.Path(__file__).with_name("vmas_navigation.py")
            command = [args.vmas_python, str(script), "--num-envs", str(args.num_envs), "--threads", str(threads),
                       "--steps", str(args.steps), "--warmup", str(args.warmup)]
            print(subprocess.run(command, check=True, capture_output=True, text=True).stdout.strip(), flush=True)


if __name__ == "__main__":
    main()
