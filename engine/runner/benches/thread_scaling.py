#!/usr/bin/env python3
"""What a second core gives swarmsim, against what this machine gives two
independent runs.

For each workload (go-to-goal and F2 in the anchor scene, at each size), in
turns, `--rounds` times:

  1 thread       `swarmsim bench --threads 1` pinned to CPU 1
  2 threads      `swarmsim bench --threads 2` on CPUs 0 and 1
  two at once    two `--threads 1` runs started together, one on CPU 0 and
                 one on CPU 1: their summed throughput over the 1-thread
                 figure is the most any 2-thread run could gain here, with
                 the memory, caches and host sharing that a VM's two cores
                 really have

The best figure of each is kept. The table gives the speed-up, the machine's
ceiling, and Amdahl's serial share s = 2 / speed-up - 1 with what it
projects for 4 and 8 threads (projections: no run uses more threads than
the machine has).

    python3 engine/runner/benches/thread_scaling.py [--sizes 10000,100000] [--rounds 3]

Build first: `cargo build --release`.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from anchor_side_by_side import F2, GO_TO_GOAL, REPO, bench_figure, cpu_model, swarmsim_args  # noqa: E402


def run(binary: Path, cpu: str, robots: int, behaviour: str, threads: int) -> float:
    args = swarmsim_args(binary, cpu, robots, behaviour, None, False, threads)
    return bench_figure(subprocess.run(args, capture_output=True, text=True, check=True).stdout, False)


def two_at_once(binary: Path, robots: int, behaviour: str) -> float:
    """The summed robot-steps/s of two 1-thread runs started together on CPUs 0 and 1."""
    procs = [
        subprocess.Popen(swarmsim_args(binary, cpu, robots, behaviour, None, False), stdout=subprocess.PIPE, text=True)
        for cpu in ("0", "1")
    ]
    total = 0.0
    for p in procs:
        out, _ = p.communicate()
        if p.returncode:
            raise RuntimeError(f"swarmsim bench failed ({p.returncode})")
        total += bench_figure(out, False)
    return total


def amdahl(speedup: float, threads: int) -> float:
    serial = max(2.0 / speedup - 1.0, 0.0)
    return 1.0 / (serial + (1.0 - serial) / threads)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,100000", help="robot counts, comma-separated")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--swarmsim", default=str(REPO / "target" / "release" / "swarmsim"))
    args = parser.parse_args()
    binary = Path(args.swarmsim)
    rows = []
    for name, behaviour in (("go-to-goal", GO_TO_GOAL), ("F2", F2)):
        for size in [int(s) for s in args.sizes.split(",")]:
            best = {"one": 0.0, "two": 0.0, "pair": 0.0}
            for _ in range(args.rounds):
                best["one"] = max(best["one"], run(binary, "1", size, behaviour, 1))
                best["two"] = max(best["two"], run(binary, "0,1", size, behaviour, 2))
                best["pair"] = max(best["pair"], two_at_once(binary, size, behaviour))
            rows.append((f"{name}, {size:,}", best))
            print(f"done: {name}, {size:,}", file=sys.stderr)
    print(f"machine: {cpu_model()}, best of {args.rounds} rounds each\n")
    print("| workload | 1 thread | 2 threads | speed-up | two 1-thread runs at once | machine's ceiling "
          "| speed-up / ceiling | s | 4 threads | 8 threads |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    fmt = lambda v: f"{v / 1e6:.2f}M"
    for label, b in rows:
        speedup, ceiling = b["two"] / b["one"], b["pair"] / b["one"]
        print(
            f"| {label} | {fmt(b['one'])} | {fmt(b['two'])} | {speedup:.2f}x | {fmt(b['pair'])} | {ceiling:.2f}x "
            f"| {speedup / ceiling:.2f} | {max(2.0 / speedup - 1.0, 0.0):.2f} | {amdahl(speedup, 4):.1f}x "
            f"| {amdahl(speedup, 8):.1f}x |"
        )


if __name__ == "__main__":
    main()
