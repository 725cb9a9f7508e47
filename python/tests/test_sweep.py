"""Sweeps and tuning from Python: the local executor, a real local Ray (2
CPUs) giving the same rows, a Ray worker killed mid-batch losing and
duplicating nothing, the tables read by pandas and polars, tuning on Ray
reaching the local and command-line front, and bad plans refused."""

from __future__ import annotations

import csv
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

import swarmsim
from swarmsim import sweep

from conftest import run_cli

ray = pytest.importorskip("ray")

PLAN = """\
name = "{name}"
scenarios = ["seed_case_1"]
seeds = {seeds}
recordings = {{ first = 1 }}

[set]
max_steps = {steps}

[axes]
"defaults.behaviour.q" = [1.0, 3.0, 5.0]
"defaults.behaviour.rho0" = [0.2, 0.6]
"""


def write_plan(folder: Path, name: str = "py_plan", seeds: int = 2, steps: int = 400) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(PLAN.format(name=name, seeds=seeds, steps=steps))
    return path


def identity(row: dict) -> dict:
    """A row without where and when it ran."""
    return {k: v for k, v in row.items() if k not in ("wall_time_s", "host")}


@pytest.fixture(scope="module")
def local_ray():
    """A real Ray on this machine with 2 CPUs, for the whole module."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_local_executor_matches_the_command_line(tmp_path, cli):
    plan = write_plan(tmp_path)
    result = sweep.run(plan, out=tmp_path / "py", threads=2)
    assert (result.ran, result.skipped, result.errors) == (12, 0, 0)
    done = run_cli(cli, "sweep", plan, "--out", tmp_path / "cli", "--threads", "1")
    assert done.returncode == 0, done.stdout + done.stderr
    cli_rows = [json.loads(line) for line in (tmp_path / "cli" / "py_plan.jsonl").read_text().splitlines()]
    assert [identity(r) for r in result.rows] == [identity(r) for r in cli_rows]
    again = sweep.run(plan, out=tmp_path / "py")
    assert (again.ran, again.skipped) == (0, 12)


def test_pandas_and_polars_read_the_tables(tmp_path):
    pandas = pytest.importorskip("pandas")
    polars = pytest.importorskip("polars")
    result = sweep.run(write_plan(tmp_path), out=tmp_path / "out", threads=2)
    frame = pandas.read_parquet(result.files["parquet"])
    assert len(frame) == 12
    assert frame["param.defaults.behaviour.q"].tolist() == [1.0] * 4 + [3.0] * 4 + [5.0] * 4
    assert frame["seed"].dtype.kind == "u" and frame["mean_path_ratio"].dtype.kind == "f"
    assert frame["final_hash"].str.len().eq(16).all()
    assert frame["run_id"].is_unique
    pl = polars.read_parquet(result.files["parquet"])
    assert pl.shape == frame.shape
    assert pl["run_id"].to_list() == frame["run_id"].tolist()
    from_csv = pandas.read_csv(result.files["csv"])
    assert from_csv["run_id"].tolist() == frame["run_id"].tolist()
    assert from_csv["mean_path_ratio"].tolist() == pytest.approx(frame["mean_path_ratio"].tolist(), rel=1e-15)
    with open(result.files["csv"]) as f:
        header = next(csv.reader(f))
    assert header == list(frame.columns)


def test_ray_gives_the_rows_the_local_executor_gives(tmp_path, local_ray):
    plan = write_plan(tmp_path)
    local = sweep.run(plan, out=tmp_path / "local", threads=2)
    on_ray = sweep.run(plan, executor="ray", out=tmp_path / "ray", batch_size=3)
    assert on_ray.ran == 12 and on_ray.errors == 0
    assert [identity(r) for r in on_ray.rows] == [identity(r) for r in local.rows]
    hosts = {r["host"] for r in on_ray.rows}
    assert hosts and "" not in hosts
    # Kept recordings were written by the workers where the rows say.
    kept = [r["recording"] for r in on_ray.rows if r["recording"]]
    assert len(kept) == 6 and all((tmp_path / "ray" / k).is_file() for k in kept)
    again = sweep.run(plan, executor="ray", out=tmp_path / "ray")
    assert (again.ran, again.skipped) == (0, 12)


def busy_workers() -> list[int]:
    """Pids of Ray workers running a sweep batch (Ray titles them after the task)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if cmdline.startswith(b"ray::_run_batch"):
            pids.append(int(entry.name))
    return pids


def test_a_killed_worker_loses_no_row_and_duplicates_none(tmp_path, local_ray):
    plan = write_plan(tmp_path, name="py_kill", seeds=4, steps=3000)
    killed: list[int] = []

    def killer():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            for pid in busy_workers():
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.01)

    thread = threading.Thread(target=killer)
    thread.start()
    result = sweep.run(plan, executor="ray", out=tmp_path / "ray", batch_size=4)
    thread.join()
    assert killed, "a worker was running a batch and was killed"
    ids = [r["run_id"] for r in result.rows]
    assert len(ids) == 24 and len(set(ids)) == 24
    journal = (tmp_path / "ray" / "py_kill.jsonl").read_text().splitlines()
    assert len(journal) == 24
    local = sweep.run(plan, out=tmp_path / "local", threads=2)
    assert [identity(r) for r in result.rows] == [identity(r) for r in local.rows]


def test_tuning_on_ray_reaches_the_local_and_command_line_front(tmp_path, local_ray, cli):
    local = sweep.tune("seed_case_1", method="mopso", particles=6, iterations=3, seed=5, threads=2)
    on_ray = sweep.tune("seed_case_1", method="mopso", particles=6, iterations=3, seed=5, executor="ray", batch_size=2)
    assert on_ray.front == local.front and on_ray.best == local.best
    assert local.evaluations == 24 and local.front
    done = run_cli(
        cli, "tune", "seed_case_1", "--method", "mopso", "--particles", "6", "--iterations", "3",
        "--seed", "5", "--out", tmp_path, "--quiet", "--rerun", "off", "--no-mcap",
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "tune_seed_case_1_mopso_front.png").read_bytes().startswith(b"\x89PNG")
    rows = list(csv.reader((tmp_path / "tune_seed_case_1_mopso_front.csv").read_text().splitlines()))[1:]
    cli_front = [([float(v) for v in r[:5]], [float(v) for v in r[5:]]) for r in rows]
    assert cli_front == [(list(x), list(f)) for x, f in local.front]
    pso = sweep.tune("seed_case_1", method="pso", particles=4, iterations=2, seed=2, executor="ray")
    assert pso == sweep.tune("seed_case_1", method="pso", particles=4, iterations=2, seed=2)


def test_plot_draws_a_png(tmp_path):
    result = sweep.run(write_plan(tmp_path), out=tmp_path / "out", threads=2)
    png = sweep.plot(result.files["parquet"], "min_clearance", by="defaults.behaviour.rho0")
    assert Path(png).read_bytes().startswith(b"\x89PNG")
    with pytest.raises(swarmsim.ScenarioError, match="not a measure"):
        sweep.plot(result.files["parquet"], "speed")
    with pytest.raises(swarmsim.ScenarioError, match="not a parameter"):
        sweep.plot(result.files["parquet"], x="defaults.behaviour.k")


def test_bad_plans_and_arguments_raise_located_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PLAN.format(name="bad", seeds=2, steps=100).replace("[1.0, 3.0, 5.0]", "[]"))
    with pytest.raises(swarmsim.ScenarioError, match=r"bad\.toml:10:1: .*empty"):
        sweep.run(bad, out=tmp_path / "never")
    assert not (tmp_path / "never").exists()
    plan = write_plan(tmp_path)
    with pytest.raises(swarmsim.ScenarioError, match="executor"):
        sweep.run(plan, executor="dask")
    with pytest.raises(swarmsim.ScenarioError, match="shard"):
        sweep.run(plan, shard="0/2")
    for threads in (0, 10**6, 2**64, True, 1.5):
        with pytest.raises(swarmsim.ScenarioError, match="threads"):
            sweep.run(plan, threads=threads)
    with pytest.raises(swarmsim.ScenarioError, match="executor='ray'"):
        sweep.run(plan, address="auto")
    for retries in (-5, "x"):
        with pytest.raises(swarmsim.ScenarioError, match="max_retries"):
            sweep.run(plan, executor="ray", max_retries=retries)
    with pytest.raises(swarmsim.ScenarioError, match="batch_size"):
        sweep.run(plan, executor="ray", batch_size=0)
    s = swarmsim._core.Sweep(str(plan), str(tmp_path / "rows"))
    with pytest.raises(swarmsim.ScenarioError, match="not a sweep row"):
        s.add_rows(["{}"])
    # The table is this sweep's until it is closed: a second writer is refused.
    other = swarmsim._core.Sweep(str(plan), str(tmp_path / "rows"))
    with pytest.raises(swarmsim.SimulationError, match="another sweep"):
        other.finish()
    s.close()
    other.finish()
    with pytest.raises(swarmsim.ScenarioError, match="not a run spec"):
        swarmsim._core.execute_run("[]", str(tmp_path))
    with pytest.raises(swarmsim.ScenarioError, match="method"):
        sweep.tune("seed_case_1", method="nsga2")
