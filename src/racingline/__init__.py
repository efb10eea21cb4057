"""racingline: the fastest line around a track for a given vehicle."""

from .errors import InputError
from .laptime import LapResult, lap_time
from .vehicle import Vehicle

__all__ = ["InputError", "LapResult", "Vehicle", "lap_time"]
__version__ = "0.1.0"


def _register_env() -> None:
    """Register `racingline/Race-v0` if Gymnasium is loaded (so that gym.make finds it;
    `gym.make("racingline:racingline/Race-v0")` always works), without importing it here."""
    import sys

    gym = sys.modules.get("gymnasium")
    if gym is not None and "racingline/Race-v0" not in gym.registry:
        gym.register(id="racingline/Race-v0", entry_point="racingline.sim.env:RaceEnv",
                     max_episode_steps=6000)


_register_env()
