"""Run a shipped scenario from Python, gather the state every step, plot the paths.

    python script_and_plot.py [OUT.png] [--scenario NAME] [--steps N]

Writes the figure to OUT.png (default: showcase_paths.png in the current folder).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import swarmsim  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", nargs="?", type=Path, default=None, help="the PNG to write")
    parser.add_argument("--scenario", default="showcase", help="a shipped scenario name, or a path")
    parser.add_argument("--steps", type=int, default=None, help="most steps (default: the scenario's max_steps)")
    args = parser.parse_args()
    out = args.out or Path(f"{args.scenario}_paths.png")

    sim = swarmsim.Simulation(args.scenario, max_steps=args.steps)
    xs, ys = [sim.state["x"]], [sim.state["y"]]
    collisions = []
    while not sim.finished:
        sim.step()
        state = sim.state
        xs.append(state["x"])
        ys.append(state["y"])
        collisions += [(e["robot"], state["x"][e["robot"]], state["y"][e["robot"]]) for e in sim.events if e["kind"] == "collision"]
    paths_x, paths_y = np.stack(xs), np.stack(ys)  # (steps + 1, robots)
    final = sim.state

    fig, ax = plt.subplots(figsize=(8, 6))
    for robot in sim.robots:
        k = robot["id"]
        (line,) = ax.plot(paths_x[:, k], paths_y[:, k], lw=1.2, label=robot["name"])
        ax.plot(paths_x[0, k], paths_y[0, k], "o", color=line.get_color(), ms=4)
        if not np.isnan(final["goal_x"][k]):
            ax.plot(final["goal_x"][k], final["goal_y"][k], "x", color=line.get_color(), ms=7)
    for _, x, y in collisions:
        ax.plot(x, y, "r*", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    reached = int(final["reached"].sum())
    ax.set_title(f"{sim.name}: {sim.step_count} steps, {reached}/{sim.num_robots} reached, hash {sim.state_hash:016x}")
    if sim.num_robots <= 12:
        ax.legend(fontsize="small", loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out} ({sim.step_count} steps, {reached}/{sim.num_robots} robots reached their goals)")


if __name__ == "__main__":
    main()
