#!/usr/bin/env python3
"""swarmsim against the hand-written structure-of-arrays loop in
../shared/anchor-soa, side by side in one run, on this machine.

For each workload, the anchor and `swarmsim bench --scene anchor` take turns,
`--rounds` times, each pinned to the same CPU. The best figure of each is
kept, and one table prints with the ratio swarmsim / anchor:

  (a) go-to-goal with collisions detected (not resolved), N robots
  (b) F2 with the anchor's constants (k 3, P 5, Q 5, c 1.5, rho0 0.2, Fmax 100)
  (c) sonar: 1,000 P3-DX robots, 16 sonars x 5 rays, among 1,000 obstacles

swarmsim times steps 50..100 of the scene, as the anchor does. It runs with
its default proximity horizon (1 m: every robot's clearance and separation
measured up to 1 m), and again with `--horizon` (default 0.3 m) to show what
those measures cost. The anchor measures overlaps and the nearest obstacle
only.

    python3 engine/runner/benches/anchor_side_by_side.py [--sizes 10000] [--rounds 3]

Build first: `cargo build --release` (swarmsim); the anchor is built here
with its own target folder.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
ANCHOR = REPO.parent / "shared" / "anchor-soa"

GO_TO_GOAL = '{ type = "go_to_goal", k_v = 10.0, k_omega = 4.0 }'
F2 = '{ type = "f2", k = 3.0, p = 5.0, q = 5.0, c = 1.5, rho0 = 0.2, fmax = 100.0 }'


def cpu_model() -> str:
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def build_anchor(target: Path) -> Path:
    subprocess.run(
        ["cargo", "build", "--release", "--quiet"],
        cwd=ANCHOR,
        env={**os.environ, "CARGO_TARGET_DIR": str(target)},
        check=True,
    )
    return target / "release" / "anchor-soa"


def anchor(binary: Path, only: str, size: int, cpu: str) -> float:
    """The anchor's median robot-steps/s (rays/s for the sonar) for one workload."""
    out = subprocess.run(
        [str(binary), "--only", only, "--sizes", str(size)],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "ANCHOR_CPU": cpu},
    ).stdout
    summary = out.split("summary:", 1)[1]
    for line in summary.splitlines():
        if line.startswith(f"({only})"):
            cells = line.split()
            figures = [c for c in cells if re.fullmatch(r"[0-9.]+[kM]", c)]
            value = figures[-1] if only == "c" else figures[0]
            return float(value[:-1]) * (1e6 if value.endswith("M") else 1e3)
    raise RuntimeError(f"no ({only}) row in the anchor's output:\n{out}")


def swarmsim_args(
    binary: Path, cpu: str, robots: int, behaviour: str, horizon: float | None, sonar: bool, threads: int = 1
) -> list[str]:
    """The command that times steps 50..100 of the anchor scene, pinned to `cpu` (a taskset list)."""
    args = [
        "taskset", "-c", cpu, str(binary), "bench", "--scene", "anchor", "--robots", str(robots),
        "--behaviour", behaviour, "--collisions", "ignore", "--warmup", "50", "--steps", "50", "--repeat", "5",
        "--threads", str(threads),
    ]
    if sonar:
        args += ["--preset", "p3dx", "--obstacles", "1000"]
    if horizon is not None:
        args += ["--horizon", str(horizon)]
    return args


def bench_figure(stdout: str, sonar: bool) -> float:
    """The fastest robot-steps/s (whole-step rays/s for the sonar) in `swarmsim bench`'s output."""
    row = stdout.strip().splitlines()[-1].split()
    return float(row[4]) if sonar else float(row[3])


def swarmsim(binary: Path, cpu: str, robots: int, behaviour: str, horizon: float | None, sonar: bool) -> float:
    """swarmsim's fastest robot-steps/s (whole-step rays/s for the sonar) over steps 50..100."""
    args = swarmsim_args(binary, cpu, robots, behaviour, horizon, sonar)
    return bench_figure(subprocess.run(args, capture_output=True, text=True, check=True).stdout, sonar)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000", help="robot counts for (a) and (b), comma-separated")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--horizon", type=float, default=0.3)
    parser.add_argument("--cpu", default=os.environ.get("ANCHOR_CPU", "1"))
    parser.add_argument("--swarmsim", default=str(REPO / "target" / "release" / "swarmsim"))
    parser.add_argument("--anchor-target", default="/tmp/anchor-soa-target")
    args = parser.parse_args()
    anchor_bin = build_anchor(Path(args.anchor_target))
    ours = Path(args.swarmsim)
    cases = []
    for size in [int(s) for s in args.sizes.split(",")]:
        cases.append((f"(a) go-to-goal + collisions, {size:,}", "a", size, GO_TO_GOAL, False))
        cases.append((f"(b) F2, {size:,}", "b", size, F2, False))
    cases.append(("(c) sonar, 1,000 P3-DX x 16 x 5 rays (rays/s)", "c", 1000, GO_TO_GOAL, True))
    rows = []
    for label, only, size, behaviour, sonar in cases:
        best = {"anchor": 0.0, "default": 0.0, "short": 0.0}
        for _ in range(args.rounds):
            best["anchor"] = max(best["anchor"], anchor(anchor_bin, only, size, args.cpu))
            best["default"] = max(best["default"], swarmsim(ours, args.cpu, size, behaviour, None, sonar))
            best["short"] = max(best["short"], swarmsim(ours, args.cpu, size, behaviour, args.horizon, sonar))
        rows.append((label, best))
        print(f"done: {label}", file=sys.stderr)
    print(f"machine: {cpu_model()}, pinned to CPU {args.cpu}, best of {args.rounds} rounds each\n")
    h = args.horizon
    print(f"| workload | anchor | swarmsim (horizon 1 m) | ratio | swarmsim (horizon {h} m) | ratio |")
    print("|---|---|---|---|---|---|")
    fmt = lambda v: f"{v / 1e6:.2f}M"
    for label, b in rows:
        print(
            f"| {label} | {fmt(b['anchor'])} | {fmt(b['default'])} | {b['default'] / b['anchor']:.2f}x "
            f"| {fmt(b['short'])} | {b['short'] / b['anchor']:.2f}x |"
        )


if __name__ == "__main__":
    main()
