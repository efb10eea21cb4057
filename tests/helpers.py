"""Shared helpers: where the shared data lives (../shared beside the repository), the real
tracks of the TUM racetrack database, the benchmark cars and the slow reference model."""

from __future__ import annotations

import importlib.util
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from racingline import Vehicle
from racingline.track import Track, load_track

SHARED = Path(__file__).resolve().parents[2] / "shared"
TUM = SHARED / "tracks" / "tum-racetrack-database"
BENCH = SHARED / "bench"
CARS = ("formula", "gt", "road")


def shared_file(*parts: str) -> Path:
    """A file under shared/, or a clean skip where that copy of shared/ lacks it."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not found: {path}")
    return path


@cache
def _tum_track(name: str) -> Track:
    return load_track(TUM / "tracks" / f"{name}.csv")


def tum_track(name: str) -> Track:
    """A real track of the TUM racetrack database (skips when shared/ is missing)."""
    shared_file("tracks", "tum-racetrack-database", "tracks", f"{name}.csv")
    return _tum_track(name)


def tum_raceline(name: str) -> np.ndarray:
    path = shared_file("tracks", "tum-racetrack-database", "racelines", f"{name}.csv")
    return np.loadtxt(path, delimiter=",", comments="#")


def bench_car(name: str) -> Vehicle:
    """A benchmark car from shared/bench/cars (skips when missing)."""
    return Vehicle.load(shared_file("bench", "cars", f"{name}.toml"))


@cache
def _reference():
    spec = importlib.util.spec_from_file_location("reference_laptime",
                                                  BENCH / "reference_laptime.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["reference_laptime"] = module  # its dataclass looks itself up there
    spec.loader.exec_module(module)
    return module


def reference():
    """The slow reference lap-time model of shared/bench (skips when missing)."""
    shared_file("bench", "reference_laptime.py")
    return _reference()


def circle(radius: float, n: int) -> np.ndarray:
    """n points evenly spaced on a counter-clockwise circle about the origin."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(th), radius * np.sin(th)])
