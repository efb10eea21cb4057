"""Pass lines (issue 19): the fastest line past another car, planned by racingline's own
optimizer inside a corridor narrowed to one side of that car.

The other car's offset at each vertex (NaN where it is not in the way: outside the pass) bounds
the corridor: passing on the left, the line's offset stays at least half of each car's width
and `gap_m` to the left of the other's (on the right, as far to the right); the track's own
bounds (5.3) hold as well, and the optimizer (`optimize`, mintime by default) finds the fastest
line in what is left. Where the track leaves no room for that (the other car on the edge of
that side), the pass cannot be made: a one-line error naming the place, or with
`squeeze=True` the bound moved back onto the track there (the line on the edge; `PassLine.
clear` says where the gap is kept), which is what a full lap of pass lines needs (a robot's
line to each side of a car that drives its own line, `torcs.plan`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .optimize import OptimizeResult, optimize
from .track import Track
from .vehicle import Vehicle

SIDES = {"left": 1.0, "right": -1.0}  # the pass's side: the sign of its offsets' direction
GAP_M = 0.8  # m: the room left between the two cars beside each other, unless given


@dataclass(frozen=True)
class PassLine:
    """A pass line: its side, the corridor's bounds it was planned in, where it keeps the full
    gap to the other car (`clear`; True where that car is not in the way), and the optimizer's
    result (offsets, points, the lap's time and speeds)."""

    side: str
    lo_m: np.ndarray
    hi_m: np.ndarray
    clear: np.ndarray
    result: OptimizeResult

    @property
    def offsets_m(self) -> np.ndarray:
        return self.result.offsets

    @property
    def v_mps(self) -> np.ndarray:
        """The line's speed at each vertex (the lap-time estimate's)."""
        return np.asarray(self.result.lap.v_mps[:len(self.result.offsets)])


def pass_corridor(track: Track, vehicle: Vehicle, other_m: np.ndarray, side: str, *,
                  gap_m: float = GAP_M, other_width_m: float | None = None,
                  squeeze: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corridor (lo_m, hi_m) beside a car at offsets `other_m` (NaN: not in the way) on
    `side` ("left" or "right"), and where it keeps the full gap (`clear`). The other car is
    `other_width_m` wide (None: as wide as `vehicle`)."""
    if side not in SIDES:
        raise InputError(f"side: expected left or right, got '{side}'")
    other = np.asarray(other_m, dtype=np.float64)
    if other.shape != (track.n,):
        raise InputError(f"other_m: needs {track.n} offsets (NaN where the car is not in the "
                         f"way), got {other.shape[0] if other.ndim else 0}")
    if not gap_m >= 0.0 or not np.isfinite(gap_m):
        raise InputError(f"gap_m: must be >= 0, got {gap_m}")
    width = vehicle.width_m if other_width_m is None else float(other_width_m)
    if not width > 0.0:
        raise InputError(f"other_width_m: must be > 0, got {other_width_m}")
    reach = 0.5 * (vehicle.width_m + width) + gap_m
    t_lo, t_hi = track.bounds(vehicle.width_m)
    lo, hi = np.full(track.n, -np.inf), np.full(track.n, np.inf)
    there = np.isfinite(other)
    if SIDES[side] > 0.0:
        lo[there] = other[there] + reach
        clear = ~there | (lo <= t_hi)
        if squeeze:
            lo = np.minimum(lo, t_hi)
    else:
        hi[there] = other[there] - reach
        clear = ~there | (hi >= t_lo)
        if squeeze:
            hi = np.maximum(hi, t_lo)
    return lo, hi, clear


def pass_line(track: Track, vehicle: Vehicle, other_m: np.ndarray, side: str, *,
              gap_m: float = GAP_M, other_width_m: float | None = None, squeeze: bool = False,
              model: str = "point-mass", method: str = "mintime",
              init: np.ndarray | None = None) -> PassLine:
    """The fastest line for `vehicle` (under the lap-time `model`, by `method`) past a car at
    offsets `other_m` on `side`, inside `pass_corridor`'s corridor; `init`: the start offsets
    (None: the method's own)."""
    lo, hi, clear = pass_corridor(track, vehicle, other_m, side, gap_m=gap_m,
                                  other_width_m=other_width_m, squeeze=squeeze)
    res = optimize(track, vehicle, method=method, model=model, corridor=(lo, hi), init=init)
    return PassLine(side, lo, hi, clear, res)
