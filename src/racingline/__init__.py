"""racingline: the fastest line around a track for a given vehicle."""

from .errors import InputError
from .laptime import LapResult, lap_time
from .vehicle import Vehicle

__all__ = ["InputError", "LapResult", "Vehicle", "lap_time"]
__version__ = "0.1.0"
