"""Sweeps and tuning on this machine or on a Ray cluster.

:func:`run` runs a sweep plan (the TOML file ``swarmsim sweep`` reads) and
returns its provenance rows. ``executor="local"`` runs it in Rust on every
core, exactly as the command line does; ``executor="ray"`` sends batches of
runs as Ray tasks to an existing cluster (``address``) or to a local one.
Each run is a self-contained spec (the parameterised scenario text, the
seed), so workers need no plan or scenario files. Rows are identical
between executors except ``wall_time_s`` and ``host``.

A worker that dies mid-batch has its batch retried by Ray (``max_retries``);
the journal takes one row per run, so a retry never duplicates one. Rows go
to the journal as each batch ends: an interrupted driver resumes where it
stopped, as the command line does.

:func:`tune` runs ``swarmsim tune``'s PSO or MOPSO, evaluating each
iteration's particles through the same executors. With one seed the front
is the same on either executor, and the same as the command line's.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from . import _core

__all__ = ["SweepResult", "TuneResult", "run", "tune", "plot"]

EXECUTORS = ("local", "ray")


@dataclass
class SweepResult:
    """What a sweep left: its rows (plan order) and where the table is."""

    rows: list[dict[str, Any]]
    files: dict[str, str]
    ran: int
    skipped: int
    errors: int
    seconds: float

    def to_pandas(self):  # pragma: no cover - a convenience over pandas itself
        """The Parquet table as a pandas DataFrame."""
        import pandas

        return pandas.read_parquet(self.files["parquet"])


@dataclass
class TuneResult:
    """A tuning's chosen parameters, its front and what it cost."""

    best: list[float]
    front: list[tuple[list[float], list[float]]] = field(default_factory=list)
    evaluations: int = 0


def _check_executor(executor: str) -> None:
    if executor not in EXECUTORS:
        raise _core.ScenarioError(f"executor is one of {EXECUTORS}, not {executor!r}")


def _default_threads(threads: int | None) -> int:
    if threads is None:
        return min(os.cpu_count() or 1, 1024)
    if not (_is_count(threads) and 1 <= threads <= 1024):
        raise _core.ScenarioError(f"threads must be an integer from 1 to 1024, not {threads!r}")
    return threads


def run(
    plan: str | os.PathLike,
    executor: str = "local",
    address: str | None = None,
    *,
    out: str | os.PathLike | None = None,
    shard: str | None = None,
    threads: int | None = None,
    retry_errors: bool = False,
    batch_size: int | None = None,
    max_retries: int = 3,
) -> SweepResult:
    """Runs the sweep plan at ``plan`` and returns its rows.

    ``out`` is the folder for the table and recordings (default
    ``sweeps/<name>``); ``shard`` (``"i/n"``) runs one slice of the plan.
    Runs already in the table are skipped. For ``executor="ray"``,
    ``address`` names an existing cluster (``"auto"``, ``"ray://host:10001"``);
    without it, and with no Ray already initialised, a local Ray with
    ``threads`` CPUs is started and shut down again. ``batch_size`` runs go
    in one task (default: about four tasks per CPU).
    """
    _check_executor(executor)
    threads = _default_threads(threads)
    if executor == "local" and (address is not None or batch_size is not None):
        raise _core.ScenarioError("address and batch_size are for executor='ray'; the local executor takes threads")
    _check_ray_arguments(batch_size, max_retries)
    sweep = _core.Sweep(os.fspath(plan), None if out is None else os.fspath(out), shard)
    try:
        if executor == "local":
            counts = sweep.run_local(threads=threads, retry_errors=retry_errors, quiet=True)
            rows = [json.loads(r) for r in sweep.finish()]
            return SweepResult(rows, dict(sweep.files), counts["ran"], counts["skipped"], counts["errors"], counts["seconds"])
        return _run_on_ray(sweep, address, threads, retry_errors, batch_size, max_retries)
    finally:
        sweep.close()


def _run_batch(specs: list[str], out: str) -> list[str]:
    """One Ray task: run each spec, return the rows (JSON)."""
    return [_core.execute_run(spec, out) for spec in specs]


def _evaluate_batch(scenarios: list[str], method: str, points: list[list[float]]) -> list[list[float]]:
    """One Ray task: the objective values of some of an iteration's particles."""
    return _core.evaluate_f2(scenarios, method, points)


class _Ray:
    """Ray, initialised for the length of a ``with`` block unless it already was."""

    def __init__(self, address: str | None, threads: int):
        try:
            import ray
        except ImportError as e:  # pragma: no cover - depends on the machine
            raise _core.SimulationError("executor='ray' needs Ray: pip install 'ray>=2'") from e
        self.ray = ray
        self.address = address
        self.threads = threads
        self.started = False

    def __enter__(self):
        if not self.ray.is_initialized():
            if self.address is None:
                self.ray.init(num_cpus=self.threads, include_dashboard=False, log_to_driver=False)
            else:
                self.ray.init(address=self.address, log_to_driver=False)
            self.started = True
        return self.ray

    def __exit__(self, *exc):
        if self.started:
            self.ray.shutdown()


def _is_count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _check_ray_arguments(batch_size: int | None, max_retries: int) -> None:
    """Refuses bad Ray settings before Ray starts."""
    if batch_size is not None and not (_is_count(batch_size) and batch_size >= 1):
        raise _core.ScenarioError(f"batch_size must be a positive integer, not {batch_size!r}")
    if not (_is_count(max_retries) and max_retries >= 0):
        raise _core.ScenarioError(f"max_retries must be an integer >= 0, not {max_retries!r}")


def _chunks(items: Sequence, size: int) -> list[list]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def _batch_size(count: int, cpus: int, batch_size: int | None) -> int:
    """The runs (or particles) per task: as asked, else about four tasks per CPU."""
    if batch_size is not None:
        return batch_size
    return max(1, math.ceil(count / (4 * max(1, cpus))))


def _run_on_ray(sweep, address, threads, retry_errors, batch_size, max_retries) -> SweepResult:
    import time

    pending = sweep.pending(retry_errors)
    started = time.perf_counter()
    lost: list[str] = []
    with _Ray(address, threads) as ray:
        cpus = int(ray.cluster_resources().get("CPU", threads))
        task = ray.remote(num_cpus=1, max_retries=max_retries)(_run_batch)
        out = sweep.out
        refs = [task.remote(batch, out) for batch in _chunks(pending, _batch_size(len(pending), cpus, batch_size))]
        while refs:
            done, refs = ray.wait(refs, num_returns=1)
            for ref in done:
                try:
                    sweep.add_rows(ray.get(ref))
                except ray.exceptions.RayError as e:
                    # Retries spent: the batch's runs stay pending for the next run.
                    lost.append(str(e).splitlines()[0])
    seconds = time.perf_counter() - started
    rows = [json.loads(r) for r in sweep.finish()]
    if lost:
        raise _core.SimulationError(
            f"{len(lost)} batches failed on Ray after {max_retries} retries ({lost[0]}); "
            f"the table holds every other row, and running the plan again runs the rest"
        )
    ran = len(pending)
    errors = sum(1 for r in rows if r["error"] is not None)
    return SweepResult(rows, dict(sweep.files), ran, len(sweep) - ran, errors, seconds)


def tune(
    scenarios: str | Sequence[str],
    method: str = "mopso",
    particles: int = 30,
    iterations: int = 30,
    seed: int = 1,
    executor: str = "local",
    address: str | None = None,
    *,
    threads: int | None = None,
    batch_size: int | None = None,
    max_retries: int = 3,
) -> TuneResult:
    """Tunes F2's (k, P, Q, c, rho0) on ``scenarios`` as ``swarmsim tune`` does.

    Each iteration's particles are evaluated locally on ``threads`` threads,
    or as Ray tasks of ``batch_size`` particles. Returns the chosen
    parameters, the front as ``(x, f)`` pairs sorted by f1, and the
    evaluations spent.
    """
    _check_executor(executor)
    threads = _default_threads(threads)
    _check_ray_arguments(batch_size, max_retries)
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    # Files as absolute paths, so workers elsewhere in this file system find them.
    scenarios = [os.path.abspath(s) if Path(s).is_file() else s for s in scenarios]
    tuner = _core.Tuner(list(scenarios), method, particles, iterations, seed)
    if executor == "local":
        while True:
            points = tuner.ask()
            tuner.tell(points, tuner.evaluate(points, threads))
            if tuner.finished:
                break
    else:
        with _Ray(address, threads) as ray:
            cpus = int(ray.cluster_resources().get("CPU", threads))
            task = ray.remote(num_cpus=1, max_retries=max_retries)(_evaluate_batch)
            while True:
                points = tuner.ask()
                size = _batch_size(len(points), cpus, batch_size)
                refs = [task.remote(list(scenarios), method, chunk) for chunk in _chunks(points, size)]
                values = [v for chunk in ray.get(refs) for v in chunk]
                tuner.tell(points, values)
                if tuner.finished:
                    break
    best, front, evaluations = tuner.result()
    return TuneResult(best, front, evaluations)


def plot(
    table: str | os.PathLike,
    measure: str = "mean_path_ratio",
    x: str | None = None,
    by: str | None = None,
    out: str | os.PathLike | None = None,
) -> str:
    """Draws ``measure`` against the parameter ``x`` from a sweep table to PNG (see ``swarmsim sweep plot``)."""
    return _core.plot_sweep(os.fspath(table), measure, x, by, None if out is None else os.fspath(out))
