#!/usr/bin/env python3
"""pymoo's NSGA-II against our MOPSO on ZDT1, 2, 3, 4 and 6.

Both get the same budget (25,000 evaluations: NSGA-II a population of 100
for 250 generations, our MOPSO 100 particles for the initial swarm and 249
iterations) and the same seeds (1..5). For each run the hypervolume of the
final non-dominated set at the reference point (1.1, 1.1) is divided by the
hypervolume of the analytic Pareto front at the same point (closed form for
ZDT1, 2, 4 and 6; pymoo's densely sampled front for ZDT3's disconnected one).
Both optimisers' fronts are measured with pymoo's own indicator
(pymoo.indicators.hv.HV). Prints one markdown table: per problem, the mean,
min and max share and the mean wall seconds per run of each optimiser.

Our side is the already built example binary (target/release/examples/zdt_shares):
run with `--fronts DIR default` it writes its final fronts and per-run seconds,
which this script then measures. A binary built before that flag existed
exits non-zero on it; the script then falls back to parsing the binary's own
markdown table, so our shares are the ones our code computes (the caption says so).

    python3 -m pip install pymoo
    python3 engine/optimise/compare_pymoo.py [--seeds 1 2 3 4 5] [--problems zdt1 zdt3]
        [--binary target/release/examples/zdt_shares] [--evaluations 25000]

A benchmark, not a test: NSGA-II takes a few seconds per run, so the default
25 runs take a few minutes. Progress goes to stderr, the table to stdout.
"""

import argparse
import csv
import math
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pymoo
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.problems import get_problem

REPO = Path(__file__).resolve().parents[2]
DEFAULT_BINARY = REPO / "target" / "release" / "examples" / "zdt_shares"
REFERENCE = np.array([1.1, 1.1])
PROBLEMS = ("zdt1", "zdt2", "zdt3", "zdt4", "zdt6")
# Decision variables as engine/optimise/tests/problems/mod.rs defines them.
N_VAR = {"zdt1": 30, "zdt2": 30, "zdt3": 30, "zdt4": 10, "zdt6": 10}
ZDT6_F1_MIN = 0.2807753191
# What zdt_shares runs: fixed in its source (SEEDS, particles 100, iterations 249).
OURS_SEEDS = (1, 2, 3, 4, 5)
OURS_EVALUATIONS = 25_000
POPULATION = 100


def analytic_hypervolume(name, pareto_points):
    """HV of the analytic front (g = 1) at REFERENCE."""
    rx, ry = REFERENCE
    if name in ("zdt1", "zdt4"):
        # f2 = 1 - sqrt(f1), f1 in [0, 1]: int_0^1 (ry - 1 + sqrt f1) df1 + (rx - 1) ry.
        return (ry - 1.0) + 2.0 / 3.0 + (rx - 1.0) * ry
    if name == "zdt2":
        # f2 = 1 - f1^2: int_0^1 (ry - 1 + f1^2) df1 + (rx - 1) ry.
        return (ry - 1.0) + 1.0 / 3.0 + (rx - 1.0) * ry
    if name == "zdt6":
        # f2 = 1 - f1^2 on f1 in [a, 1]; nothing left of a is dominated.
        a = ZDT6_F1_MIN
        return (ry - 1.0) * (1.0 - a) + (1.0 - a**3) / 3.0 + (rx - 1.0) * ry
    if name == "zdt3":
        # Disconnected: pymoo's front, sampled densely (its pareto_front caches
        # the first call whatever the arguments, hence use_cache=False).
        front = get_problem("zdt3").pareto_front(pareto_points, use_cache=False, set_cache=False)
        return float(HV(ref_point=REFERENCE)(front))
    raise ValueError(name)


def pymoo_problem(name):
    problem = get_problem(name)
    if problem.n_var != N_VAR[name]:
        sys.exit(f"pymoo's {name} has {problem.n_var} variables, ours {N_VAR[name]}")
    return problem


def run_nsga2(name, seed, evaluations):
    """Final non-dominated objective vectors, wall seconds and evaluations spent."""
    problem = pymoo_problem(name)
    algorithm = NSGA2(pop_size=POPULATION)
    started = time.perf_counter()
    result = minimize(problem, algorithm, ("n_gen", evaluations // POPULATION), seed=seed, verbose=False)
    seconds = time.perf_counter() - started
    return np.atleast_2d(result.F), seconds, result.algorithm.evaluator.n_eval


def ours_from_fronts(binary, seeds, problems):
    """Runs the binary with --fronts; None when it does not know the flag."""
    with tempfile.TemporaryDirectory(prefix="zdt_fronts_") as tmp:
        proc = subprocess.run([str(binary), "--fronts", tmp, "default"], capture_output=True, text=True)
        seconds_csv = Path(tmp) / "seconds.csv"
        if proc.returncode != 0 or not seconds_csv.exists():
            return None
        seconds = {}
        with open(seconds_csv, newline="") as f:
            for row in csv.DictReader(f):
                seconds[(row["problem"].lower(), int(row["seed"]))] = float(row["seconds"])
        runs = {}
        for name in problems:
            for seed in seeds:
                if seed not in OURS_SEEDS:
                    continue
                path = Path(tmp) / f"default_{name}_seed{seed}.csv"
                front = np.loadtxt(path, delimiter=",", ndmin=2) if path.stat().st_size else np.empty((0, 2))
                runs[(name, seed)] = (front, seconds[(name, seed)])
        return runs


def ours_from_table(binary):
    """The binary's own table for configuration default: {problem: (mean, min, max, s per run)}."""
    proc = subprocess.run([str(binary), "default"], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{binary} default failed ({proc.returncode}): {proc.stderr.strip()}")
    rows = {}
    for line in proc.stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[0] == "default" and re.fullmatch(r"ZDT\d", cells[1]):
            rows[cells[1].lower()] = tuple(float(c) for c in cells[2:])
    return rows


def summary(shares, seconds):
    return (sum(shares) / len(shares), min(shares), max(shares), sum(seconds) / len(seconds))


def cpu_model():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    except OSError:
        return None
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return None


def problem_name(text):
    text = text.lower()
    name = text if text.startswith("zdt") else f"zdt{text}"
    if name not in PROBLEMS:
        raise argparse.ArgumentTypeError(f"{text}: one of {', '.join(PROBLEMS)}")
    return name


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--problems", type=problem_name, nargs="+", default=list(PROBLEMS))
    parser.add_argument("--binary", type=Path, default=DEFAULT_BINARY)
    parser.add_argument("--evaluations", type=int, default=25_000)
    parser.add_argument(
        "--pareto-points", type=int, default=1_000_000, help="samples of ZDT3's analytic front (default 1,000,000)"
    )
    args = parser.parse_args()
    if args.evaluations % POPULATION:
        sys.exit(f"--evaluations must be a multiple of the population ({POPULATION})")
    if not args.binary.exists():
        sys.exit(f"no binary at {args.binary}")
    hv = HV(ref_point=REFERENCE)
    optimum = {name: analytic_hypervolume(name, args.pareto_points) for name in args.problems}

    print(f"our MOPSO: {args.binary} --fronts DIR default", file=sys.stderr)
    ours_runs = ours_from_fronts(args.binary, args.seeds, args.problems)
    ours_table = None
    if ours_runs is None:
        print("  the binary does not know --fronts: parsing its table", file=sys.stderr)
        ours_table = ours_from_table(args.binary)

    notes = []
    rows = []
    for name in args.problems:
        shares, seconds = [], []
        for seed in args.seeds:
            front, secs, n_eval = run_nsga2(name, seed, args.evaluations)
            if n_eval != args.evaluations:
                notes.append(f"NSGA-II spent {n_eval} evaluations on {name.upper()} seed {seed}.")
            share = float(hv(front)) / optimum[name]
            print(f"  NSGA-II {name.upper()} seed {seed}: share {share:.4f}, {secs:.2f} s", file=sys.stderr)
            shares.append(share)
            seconds.append(secs)
        nsga2 = summary(shares, seconds)
        if ours_runs is not None:
            runs = [ours_runs[(name, seed)] for seed in args.seeds if seed in OURS_SEEDS]
            ours_shares = [float(hv(front)) / optimum[name] if len(front) else 0.0 for front, _ in runs]
            ours_seconds = [secs for _, secs in runs]
            ours = summary(ours_shares, ours_seconds) if runs else (math.nan,) * 4
        else:
            ours = ours_table.get(name, (math.nan,) * 4)
        rows.append((name, nsga2, ours))

    ours_label = "MOPSO (ours)"
    header = ["problem"] + [f"{o} {c}" for o in ("NSGA-II", ours_label) for c in ("mean", "min", "max", "s/run")]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for name, nsga2, ours in rows:
        cells = [name.upper()]
        for mean, lo, hi, secs in (nsga2, ours):
            cells += [f"{mean:.4f}", f"{lo:.4f}", f"{hi:.4f}", f"{secs:.3f}"]
        print("| " + " | ".join(cells) + " |")

    print()
    print(
        f"Hypervolume share at reference (1.1, 1.1): HV of the final non-dominated set / HV of the analytic "
        f"front ({', '.join(f'{n.upper()} {optimum[n]:.6f}' for n in args.problems)}). "
        f"Seeds {' '.join(map(str, args.seeds))}; NSGA-II (pymoo {pymoo.__version__}, defaults: SBX + "
        f"polynomial mutation) population {POPULATION} x {args.evaluations // POPULATION} generations "
        f"= {args.evaluations} evaluations; MOPSO: zdt_shares configuration default, 100 particles, "
        f"{OURS_EVALUATIONS} evaluations."
    )
    if ours_runs is not None:
        print("Both optimisers' fronts measured with pymoo.indicators.hv.HV.")
    else:
        print(
            "MOPSO shares computed by our own code (zdt_shares' hypervolume_2d against its 100,000-sample "
            "analytic front; the binary does not support --fronts), NSGA-II's by pymoo.indicators.hv.HV; "
            "MOPSO's s/run is the time for all its seeds, HV included, divided by 5."
        )
    requested = set(args.seeds)
    if requested != set(OURS_SEEDS):
        used = sorted(requested & set(OURS_SEEDS)) if ours_runs is not None else list(OURS_SEEDS)
        used_text = " ".join(map(str, used)) or "none"
        notes.append(f"MOPSO's seeds are fixed in zdt_shares (1..5): it used seeds {used_text}.")
    if args.evaluations != OURS_EVALUATIONS:
        notes.append(f"MOPSO's budget is fixed in zdt_shares at {OURS_EVALUATIONS} evaluations.")
    for note in notes:
        print(note)
    print(
        "Seconds are wall time per run: NSGA-II in one Python process (pymoo/NumPy), MOPSO compiled Rust "
        "evaluating on one thread (no pool), so they measure the language as much as the algorithm."
    )
    print()
    print(
        f"Machine: processor {platform.processor() or 'unknown'!r}; "
        f"lscpu model name {cpu_model() or 'unavailable'!r}; "
        f"Python {platform.python_version()}, NumPy {np.__version__}."
    )


if __name__ == "__main__":
    main()
