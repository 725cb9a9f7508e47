"""swarmsim: a deterministic multi-robot simulator, driven from Python.

The engine lives in the compiled extension ``swarmsim._core``:

- :class:`Simulation` runs one scenario step by step, with recordings,
  snapshots and commands for robots whose behaviour is ``external``.
- :class:`Batch` steps many copies of one scenario in Rust, one agent per
  ``external`` robot, for reinforcement learning.

The RL front-ends are submodules, imported on first use so that
``import swarmsim`` needs neither Gymnasium nor PettingZoo:

- ``swarmsim.env``: a PettingZoo ``ParallelEnv`` and a Gymnasium ``Env``.
- ``swarmsim.vector``: a Gymnasium ``VectorEnv`` over a :class:`Batch`.

``swarmsim.sweep`` runs sweep plans and tuning here or on a Ray cluster.
"""

from __future__ import annotations

import importlib
from importlib import metadata as _metadata
from typing import Any

from ._core import FORMAT_VERSION, Batch, ScenarioError, Simulation, SimulationError

try:
    __version__: str = _metadata.version("swarmsim")
except _metadata.PackageNotFoundError:
    # A source tree that was never installed has no distribution metadata.
    __version__ = "0+unknown"

__all__ = [
    "FORMAT_VERSION",
    "Batch",
    "ScenarioError",
    "Simulation",
    "SimulationError",
    "__version__",
]

# Kept out of __all__: `from swarmsim import *` must not pull in Gymnasium.
_LAZY_SUBMODULES = frozenset({"env", "vector", "sweep"})


def __getattr__(name: str) -> Any:
    """Imports ``swarmsim.env``, ``swarmsim.vector`` and ``swarmsim.sweep`` on first access."""
    if name in _LAZY_SUBMODULES:
        module = importlib.import_module(f".{name}", __name__)
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _LAZY_SUBMODULES)
