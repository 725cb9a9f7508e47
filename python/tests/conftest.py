"""Shared fixtures: the repository, the CLI binary and small inline scenarios."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# External robots beside a scripted one. Ids: pilot 0, ramp 1, steerer 2, scripted 3.
MIXED = """\
name = "py_mixed"
dt = 0.1
max_steps = 200
end_when = "max_steps"
collision_response = "stop"

[arena]
min = [0.0, 0.0]
max = [10.0, 6.0]

[defaults]
preset = "disc"
radius = 0.2
behaviour = { type = "go_to_goal", k_v = 1.0, k_omega = 3.0 }

[[robots]]
name = "pilot"
start = [1.0, 1.0]
heading = 0.0
goal = [9.0, 1.0]
behaviour = { type = "external" }

[[robots]]
name = "ramp"
start = [1.0, 2.0]
heading = 0.0
accel_max = 1.0
behaviour = { type = "external", mode = "unicycle" }

[[robots]]
name = "steerer"
start = [8.0, 2.5]
heading = 0.0
behaviour = { type = "external", mode = "point", lookahead = 0.1 }

[[robots]]
name = "scripted"
start = [1.0, 5.0]
heading = 0.0
goal = [4.0, 5.0]

# In the pilot's lane: a pilot driven straight on hits it.
[[obstacles]]
type = "disc"
centre = [4.0, 1.0]
radius = 0.4
"""

# Only go_to_goal robots (the CLI replays it), with random starts so the seed matters.
WALKERS = """\
name = "py_walkers"
seed = 4
dt = 0.1
max_steps = 150
collision_response = "stop"

[arena]
min = [0.0, 0.0]
max = [10.0, 10.0]

[defaults]
preset = "disc"
radius = 0.2
behaviour = { type = "go_to_goal", k_v = 1.0, k_omega = 3.0 }

[[robot_groups]]
name = "walkers"
count = 4
layout = { type = "random", min = [1.0, 1.0], max = [4.0, 9.0] }
goals = { type = "offset", by = [3.0, 0.0] }
"""

# One external robot with a fixed start: every episode starts the same.
SINGLE_FIXED = """\
name = "py_single"
dt = 0.1
max_steps = 60
end_when = "max_steps"
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [6.0, 4.0]

[defaults]
preset = "disc"
radius = 0.15
goal_tolerance = 0.2
behaviour = { type = "external" }

[[robots]]
name = "solo"
start = [1.0, 2.0]
heading = 0.0
goal = [5.0, 2.0]

[[obstacles]]
type = "disc"
centre = [3.0, 3.2]
radius = 0.4
"""

# Two external robots: "near" reaches its goal after 4 steps at 1 m/s, "far" after 45.
QUICK = """\
name = "py_quick"
dt = 0.1
max_steps = 30
end_when = "max_steps"
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [6.0, 4.0]

[defaults]
preset = "disc"
radius = 0.15
goal_tolerance = 0.1
behaviour = { type = "external" }

[[robots]]
name = "near"
start = [1.0, 1.0]
heading = 0.0
goal = [1.5, 1.0]

[[robots]]
name = "far"
start = [1.0, 3.0]
heading = 0.0
goal = [5.5, 3.0]
"""

HASH_LINE = re.compile(r"(\d+) steps .*final state hash ([0-9a-f]{16})")


@pytest.fixture(scope="session")
def repo() -> Path:
    """The repository root."""
    return REPO


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `swarmsim` CLI binary ($SWARMSIM_BIN, else target/release/swarmsim); skips without it."""
    path = Path(os.environ.get("SWARMSIM_BIN", REPO / "target" / "release" / "swarmsim"))
    if not path.is_file() or not os.access(path, os.X_OK):
        pytest.skip(f"no swarmsim CLI at {path} (build it or set SWARMSIM_BIN)")
    return path


def run_cli(cli: Path, *args: str | os.PathLike[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """Runs the CLI, capturing its output as text."""
    return subprocess.run(
        [str(cli), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def cli_final_hash(stdout: str) -> tuple[int, int]:
    """(steps, final state hash) from `swarmsim run`'s report line."""
    match = HASH_LINE.search(stdout)
    assert match, f"no 'final state hash' line in:\n{stdout}"
    return int(match.group(1)), int(match.group(2), 16)
