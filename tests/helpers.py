"""Shared helpers of the tests: the real tracks and racing lines of the TUM racetrack database
(bundled with the package as built-ins, so that the tests need nothing beside the clone), the
benchmark cars (the presets), the slow reference model (tests/reference_laptime.py) and
optional Python packages."""

from __future__ import annotations

import importlib
from functools import cache
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from torcs_helpers import under_ci

from racingline.circuits import TUM_DATABASE, builtin_track
from racingline.track import Track

CARS = ("formula", "gt", "road")
#: the presets' TOML files (the benchmark cars: their eight figures are the benchmark's)
CAR_FILES = Path(__file__).resolve().parents[1] / "src" / "racingline" / "cars"


@cache
def tum_track(name: str) -> Track:
    """A real track of the TUM racetrack database (the built-in of that name)."""
    return builtin_track(name)


def tum_raceline(name: str) -> np.ndarray:
    """The database's racing line of a track, (n, 2) in m."""
    return np.loadtxt(TUM_DATABASE / "racelines" / f"{name}.csv", delimiter=",", comments="#")


def car_file(name: str) -> Path:
    """A preset's TOML file (for the reference model, which reads the figures itself)."""
    return CAR_FILES / f"{name}.toml"


def need_module(name: str, extra: str) -> ModuleType:
    """An optional package the test extras install: skipped with the reason where it is
    missing, a failure under CI (which installs every extra)."""
    try:
        return importlib.import_module(name)
    except ImportError:
        why = f"{name} is not installed (pip install -e '.[{extra}]')"
        if under_ci():
            pytest.fail(f"{why}; under CI every extra is installed (.ci/run)")
        pytest.skip(why, allow_module_level=True)


def circle(radius: float, n: int) -> np.ndarray:
    """n points evenly spaced on a counter-clockwise circle about the origin."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(th), radius * np.sin(th)])
