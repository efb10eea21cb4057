"""racingline: the fastest line around a track for a given vehicle.

`racingline.lap_time`, `racingline.LapResult` and `racingline.Vehicle` are imported on first
use (PEP 562), so that importing the package (the `racingline` command does, first thing) costs
no numba: a Ctrl-C in the command's first moments reaches its handler, not a traceback.
"""

from __future__ import annotations

import importlib
from typing import Any

from .errors import InputError

__all__ = ["InputError", "LapResult", "Vehicle", "lap_time"]
__version__ = "0.1.0"
#: the public names imported on first use, and their modules
_LAZY = {"LapResult": "laptime", "lap_time": "laptime", "Vehicle": "vehicle"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


def _register_env() -> None:
    """Register `racingline/Race-v0` if Gymnasium is loaded (so that gym.make finds it;
    `gym.make("racingline:racingline/Race-v0")` always works), without importing it here."""
    import sys

    gym = sys.modules.get("gymnasium")
    if gym is not None and "racingline/Race-v0" not in gym.registry:
        gym.register(id="racingline/Race-v0", entry_point="racingline.sim.env:RaceEnv",
                     max_episode_steps=6000)


_register_env()
