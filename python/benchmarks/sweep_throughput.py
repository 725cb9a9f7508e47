"""Runs per second of one sweep plan: the local runner on 1 and on N threads,
and a local Ray with N CPUs, side by side in one process.

Each executor runs the whole plan into a fresh folder, `--repeat` times
taking turns, and the fastest of each is kept (the least disturbed on a
shared machine). Prints one JSON line with runs/s, the ratios the sweep
issue asks about, the overhead per run on Ray, and the machine.

    python3 python/benchmarks/sweep_throughput.py scenarios/plans/seed_case_1_200.toml --threads 2
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from swarmsim import sweep


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown"
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def timed(plan: str, out: Path, **kwargs) -> tuple[float, int]:
    shutil.rmtree(out, ignore_errors=True)
    started = time.perf_counter()
    result = sweep.run(plan, out=out, **kwargs)
    seconds = time.perf_counter() - started
    assert result.errors == 0 and result.ran == len(result.rows), result
    return seconds, result.ran


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plan")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--batch-size", type=int, default=None)
    args = parser.parse_args()

    import ray

    ray.init(num_cpus=args.threads, include_dashboard=False, log_to_driver=False)
    # Ray's first tasks start its worker processes: warm them up untimed.
    with tempfile.TemporaryDirectory() as warm:
        sweep.run(args.plan, executor="ray", out=Path(warm) / "w", batch_size=args.batch_size)
    best: dict[str, float] = {}
    runs = 0
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        for _ in range(args.repeat):
            for name, kwargs in [
                ("local_1", {"threads": 1}),
                (f"local_{args.threads}", {"threads": args.threads}),
                (f"ray_{args.threads}", {"executor": "ray", "batch_size": args.batch_size}),
            ]:
                seconds, runs = timed(args.plan, root / name, **kwargs)
                best[name] = min(best.get(name, float("inf")), seconds)
    ray.shutdown()
    rate = {name: runs / s for name, s in best.items()}
    local_n = rate[f"local_{args.threads}"]
    ray_n = rate[f"ray_{args.threads}"]
    print(
        json.dumps(
            {
                "plan": args.plan,
                "runs": runs,
                "machine": cpu_model(),
                "runs_per_s": {k: round(v, 2) for k, v in rate.items()},
                "local_scaling": round(local_n / rate["local_1"], 3),
                "ray_over_local": round(ray_n / local_n, 3),
                "ray_overhead_ms_per_run": round(1e3 * (best[f"ray_{args.threads}"] - best[f"local_{args.threads}"]) / runs, 3),
                "repeat": args.repeat,
            }
        )
    )


if __name__ == "__main__":
    main()
