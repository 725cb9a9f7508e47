"""Bad input raises swarmsim.ScenarioError (a ValueError) with a useful message, never a crash."""

from __future__ import annotations

import re
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import MIXED, QUICK

import swarmsim
import swarmsim.vector

BAD_RADIUS = """\
name = "bad_radius"
dt = 0.1
max_steps = 10

[arena]
min = [0.0, 0.0]
max = [5.0, 5.0]

[[robots]]
name = "r"
start = [1.0, 1.0]
radius = -1.0
behaviour = { type = "go_to_goal" }
"""


def test_exception_hierarchy() -> None:
    assert issubclass(swarmsim.ScenarioError, ValueError)
    assert issubclass(swarmsim.SimulationError, RuntimeError)


def test_bad_scenario_text_is_located() -> None:
    with pytest.raises(swarmsim.ScenarioError) as caught:
        swarmsim.Simulation(BAD_RADIUS)
    message = str(caught.value)
    match = re.search(r":(\d+):(\d+): robots\[0\]\.radius: ", message)
    assert match, message
    assert int(match.group(1)) == BAD_RADIUS.splitlines().index("radius = -1.0") + 1
    assert "-1" in message


def test_toml_syntax_error_is_located() -> None:
    text = BAD_RADIUS.replace("max_steps = 10", "max_steps = = 10")
    with pytest.raises(swarmsim.ScenarioError, match=r":3:\d+: "):
        swarmsim.Simulation(text)


def test_unknown_behaviour_parameter() -> None:
    text = QUICK.replace('behaviour = { type = "external" }', 'behaviour = { type = "external", speed = 2.0 }')
    with pytest.raises(swarmsim.ScenarioError, match="speed"):
        swarmsim.Simulation(text)


def test_nonexistent_scenario_name() -> None:
    with pytest.raises(swarmsim.ScenarioError, match="no_such_scenario_xyz"):
        swarmsim.Simulation("no_such_scenario_xyz")
    with pytest.raises(swarmsim.ScenarioError, match="no_such_scenario_xyz"):
        swarmsim.Batch("no_such_scenario_xyz", num_envs=1)


@pytest.fixture
def sim() -> swarmsim.Simulation:
    return swarmsim.Simulation(MIXED)


def u32(*values: int) -> np.ndarray:
    return np.asarray(values, dtype=np.uint32)


def f64(*values: float) -> np.ndarray:
    return np.asarray(values, dtype=np.float64)


def test_wrong_length_arrays(sim: swarmsim.Simulation) -> None:
    with pytest.raises(swarmsim.ScenarioError):
        sim.set_commands(u32(0, 1), f64(0.5), f64(0.0, 0.0))
    with pytest.raises(swarmsim.ScenarioError):
        sim.set_point_velocities(u32(2), f64(0.1, 0.2), f64(0.0))


def test_wrong_dtype(sim: swarmsim.Simulation) -> None:
    with pytest.raises(swarmsim.ScenarioError):
        sim.set_commands(np.array(["pilot"]), np.array(["fast"]), np.array(["left"]))


def test_nan_and_inf_commands(sim: swarmsim.Simulation) -> None:
    with pytest.raises(swarmsim.ScenarioError):
        sim.set_commands(u32(0), f64(np.nan), f64(0.0))
    with pytest.raises(swarmsim.ScenarioError):
        sim.set_point_velocities(u32(2), f64(0.0), f64(np.inf))


def test_unknown_robot_id(sim: swarmsim.Simulation) -> None:
    with pytest.raises(swarmsim.ScenarioError, match="99"):
        sim.set_commands(u32(99), f64(0.5), f64(0.0))


def test_rejected_commands_change_nothing(sim: swarmsim.Simulation) -> None:
    reference = swarmsim.Simulation(MIXED)
    with pytest.raises(swarmsim.ScenarioError):
        sim.set_commands(u32(0, 99), f64(0.5, 0.5), f64(0.0, 0.0))
    sim.step(5)
    reference.step(5)
    assert sim.state_hash == reference.state_hash


def test_bad_snapshot_bytes(sim: swarmsim.Simulation) -> None:
    with pytest.raises(swarmsim.ScenarioError):
        swarmsim.Simulation.from_snapshot(b"this is not a snapshot")
    snap = sim.snapshot()
    with pytest.raises(swarmsim.ScenarioError):
        swarmsim.Simulation.from_snapshot(snap[: len(snap) // 2])


def test_bad_snapshot_params(sim: swarmsim.Simulation) -> None:
    with pytest.raises(swarmsim.ScenarioError, match="k_v"):
        swarmsim.Simulation.from_snapshot(sim.snapshot(), params={"defaults.behaviour.k_v": -1.0})


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"threads": 0}, "threads"), ({"threads": -1}, "threads"), ({"num_envs": 0}, "num_envs"), ({"num_envs": -3}, "num_envs")],
)
def test_batch_counts_below_one_are_refused_by_name(kwargs: dict, name: str) -> None:
    args = {"num_envs": 2, **kwargs}
    with pytest.raises(swarmsim.ScenarioError, match=f"{name} must be at least 1"):
        swarmsim.Batch(QUICK, **args)
    with pytest.raises(swarmsim.ScenarioError, match=f"{name} must be at least 1"):
        swarmsim.vector.VectorEnv(QUICK, **args)


def test_batch_step_with_wrong_actions() -> None:
    batch = swarmsim.Batch(QUICK, num_envs=2)
    batch.reset()
    with pytest.raises(swarmsim.ScenarioError):
        batch.step(np.zeros((2, batch.num_agents, 3), dtype=np.float32))
    with pytest.raises(swarmsim.ScenarioError):
        batch.step(np.zeros((3, batch.num_agents, 2), dtype=np.float32))
    actions = np.zeros((2, batch.num_agents, 2), dtype=np.float64)
    actions[1, 0, 1] = np.nan
    with pytest.raises(swarmsim.ScenarioError):
        batch.step(actions)
    # The batch is still usable.
    batch.step(np.zeros((2, batch.num_agents, 2), dtype=np.float32))
    assert batch.step_count(0) == 1


def test_bad_input_never_kills_the_interpreter() -> None:
    code = textwrap.dedent(
        f"""
        import numpy as np, swarmsim
        MIXED = {MIXED!r}
        sim = swarmsim.Simulation(MIXED)
        attempts = [
            lambda: swarmsim.Simulation("[[[ not toml"),
            lambda: swarmsim.Simulation("no_such_scenario_xyz"),
            lambda: sim.set_commands(np.array([0, 1], np.uint32), np.array([0.5]), np.array([0.0, 0.0])),
            lambda: sim.set_commands(np.array(["a"]), np.array(["b"]), np.array(["c"])),
            lambda: sim.set_commands(np.array([0], np.uint32), np.array([np.nan]), np.array([0.0])),
            lambda: sim.set_commands(np.array([12345], np.uint32), np.array([0.5]), np.array([0.0])),
            lambda: swarmsim.Simulation.from_snapshot(b"\\x00" * 64),
            lambda: swarmsim.Batch(MIXED, num_envs=1).step(np.zeros((1, 1, 1))),
        ]
        for attempt in attempts:
            try:
                attempt()
            except Exception:
                pass
        sim.step(3)
        print("alive", sim.step_count)
        """
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    assert "alive 3" in result.stdout


def test_a_panic_inside_the_engine_is_a_simulation_error() -> None:
    from swarmsim import _core

    with pytest.raises(swarmsim.SimulationError, match="internal error in the engine.*deliberate"):
        _core._panic_inside("deliberate")
    # The interpreter and other simulations carry on.
    assert swarmsim.Simulation(QUICK).step(3) == 3


def test_scenario_names_resolve_in_the_folder_swarmsim_scenarios_names(tmp_path) -> None:
    (tmp_path / "mine.toml").write_text(QUICK)
    code = (
        "import swarmsim\n"
        "print(swarmsim.Simulation('mine').name)\n"
        "try:\n"
        "    swarmsim.Simulation('showcase')\n"
        "except swarmsim.ScenarioError as e:\n"
        "    print('refused', str(tmp_path) in str(e))\n"
    ).replace("str(tmp_path)", repr(str(tmp_path)))
    env = {**os.environ, "SWARMSIM_SCENARIOS": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["py_quick", "refused", "True"], out.stdout
