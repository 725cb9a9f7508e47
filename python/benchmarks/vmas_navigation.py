#!/usr/bin/env python3
"""Throughput of VMAS's `navigation` scenario on the CPU.

Run it with the VMAS virtualenv's interpreter (see README.md beside this file):

    /tmp/vmas-venv/bin/python python/benchmarks/vmas_navigation.py \
        --num-envs 1000 --agents 10 --threads 1

It builds

    vmas.make_env(scenario="navigation", num_envs=N, device="cpu",
                  continuous_actions=True, n_agents=A, seed=S)

and leaves every other setting at VMAS's default. In VMAS 1.5.2 those defaults
are:
  * world: dt 0.1 s, 2 physics substeps per step, drag 0.25, unbounded
    (enforce_bounds=False), holonomic agents with a 2-D force action in
    [-1, 1] (u_range 1.0);
  * collisions=True: agents (radius 0.1) collide with each other, and each one
    carries a 12-ray lidar of range 0.35 that sees other agents only;
  * observation per agent: pos (2) + vel (2) + agent-to-goal vector (2)
    + 12 lidar readings = 18 floats;
  * one goal per agent (agents_with_same_goal=1), shared reward, collision
    penalty -1;
  * max_steps=None (infinite horizon). VMAS does not reset finished envs by
    itself, and this script does not either: it steps all envs for the whole
    run (with random actions hardly any env finishes).

Each timed step draws a random action for every agent (uniform in its action
range, as env.get_random_action does), calls env.step, and so computes
observations, rewards, dones and infos as VMAS always does. A warm-up runs
first and is not timed. Prints one JSON line.
"""

import argparse
import json
import sys
import time


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--num-envs", type=int, default=1000)
    p.add_argument("--agents", type=int, default=10)
    p.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    p.add_argument("--steps", type=int, default=200, help="timed steps")
    p.add_argument("--warmup", type=int, default=10, help="untimed steps first")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--actions",
        choices=["uniform", "vmas"],
        default="uniform",
        help="uniform: one torch.rand call per step for all agents; "
        "vmas: env.get_random_actions() (slower: it swaps RNG states per agent)",
    )
    args = p.parse_args(argv)

    import torch

    # Before any torch work, so the intra-op pool has this size from the start.
    torch.set_num_threads(args.threads)
    import vmas

    env = vmas.make_env(
        scenario="navigation",
        num_envs=args.num_envs,
        device="cpu",
        continuous_actions=True,
        n_agents=args.agents,
        seed=args.seed,
    )
    obs = env.reset()
    assert len(obs) == args.agents

    # Action bounds per agent (all navigation agents share them).
    lows = []
    highs = []
    for agent in env.agents:
        u = agent.action.u_range_tensor.to(torch.float32)
        lows.append(-u)
        highs.append(u)
    low = torch.stack(lows)[:, None, :]  # (A, 1, act)
    span = (torch.stack(highs) - torch.stack(lows))[:, None, :]
    act_size = low.shape[-1]
    gen = torch.Generator().manual_seed(args.seed)

    def random_actions():
        if args.actions == "vmas":
            return env.get_random_actions()
        u = torch.rand((args.agents, args.num_envs, act_size), generator=gen)
        return list(low + u * span)

    for _ in range(args.warmup):
        obs, rews, dones, infos = env.step(random_actions())

    t0 = time.perf_counter()
    for _ in range(args.steps):
        obs, rews, dones, infos = env.step(random_actions())
    seconds = time.perf_counter() - t0

    # Touch the outputs so nothing is left unevaluated (torch on CPU is eager,
    # but this also checks the shapes).
    assert obs[0].shape == (args.num_envs, obs[0].shape[1])
    finished = int(dones.sum())

    agent_steps = args.num_envs * args.agents * args.steps
    out = {
        "sim": "vmas",
        "scenario": "navigation",
        "num_envs": args.num_envs,
        "n_agents": args.agents,
        "threads": args.threads,
        "steps": args.steps,
        "seconds": round(seconds, 6),
        "agent_steps_per_s": round(agent_steps / seconds, 1),
        "env_steps_per_s": round(args.num_envs * args.steps / seconds, 1),
        "obs_dim": int(obs[0].shape[1]),
        "actions": args.actions,
        "envs_done_at_end": finished,
        "vmas": vmas.__version__,
        "torch": torch.__version__,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
