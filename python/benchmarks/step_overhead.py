"""`Simulation.step` from Python against the CLI bench's step of the same scene.

Both run in this process, alternating, on the scene `swarmsim bench --robots N`
generates (go-to-goal discs among random obstacles, collisions on). Prints
robot-steps per second for each, fastest of --repeat, and their ratio.

    python python/benchmarks/step_overhead.py --robots 10000 --repeat 5
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import swarmsim
from swarmsim import _core


def python_loop(text: str, warmup: int, steps: int, robots: int) -> float:
    sim = swarmsim.Simulation(text)
    sim.step(warmup)
    started = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return robots * steps / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", type=int, default=10_000)
    parser.add_argument("--obstacles", type=int, default=0)
    parser.add_argument("--behaviour", default="go_to_goal")
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    text = _core.bench_scenario(args.robots, args.obstacles, args.behaviour, args.warmup + args.steps)
    cli, python = [], []
    for _ in range(args.repeat):
        cli.append(_core.bench_measure(args.robots, args.obstacles, args.behaviour, args.warmup, args.steps, 1))
        python.append(python_loop(text, args.warmup, args.steps, args.robots))
    result = {
        "robots": args.robots,
        "behaviour": args.behaviour,
        "cli_bench_robot_steps_per_s": max(cli),
        "python_step_robot_steps_per_s": max(python),
        "python_cost_over_cli": max(cli) / max(python),
        "machine": platform.processor() or platform.machine(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
