"""The optimisation problem: a track, a vehicle, what to minimise; decision = one offset per
vertex (5.2) inside the bounds (5.3). Kept apart from the algorithms (as pymoo does)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..kernels import KernelArgs
from ..laptime import MODE_ID, MODELS, MODES, model_table, mu_array
from ..objectives import objective_id, objective_kernel
from ..road import road_rows
from ..track import Track
from ..vehicle import Vehicle


@dataclass(frozen=True, eq=False)
class LineProblem:
    track: Track
    vehicle: Vehicle
    objective: str = "time"
    mode: str = "flying"
    pins: tuple[tuple[int, float], ...] = ()  # (vertex, offset_m): the line passes there
    model: str = "point-mass"  # the lap-time model (laptime.MODELS)
    # (lo_m, hi_m): the line's offsets at each vertex kept inside these as well as on the track
    # (a corridor: a pass line beside a car, `racingline.passing`); None: the whole track
    corridor: tuple[np.ndarray, np.ndarray] | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        objective_id(self.objective)
        if self.model not in MODELS:
            raise InputError(f"unknown model '{self.model}' (models: {', '.join(MODELS)})")
        if self.mode not in MODES:
            raise InputError(f"unknown lap mode '{self.mode}' (modes: {', '.join(MODES)})")
        if (self.mode == "open") == self.track.closed:
            raise InputError(f"track '{self.track.name}': mode '{self.mode}' needs "
                             f"{'an open' if self.mode == 'open' else 'a closed'} track")
        self.bounds  # noqa: B018  (validates that the car fits everywhere)

    @property
    def n(self) -> int:
        return self.track.n

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest offset per vertex (5.3); a pinned vertex has lo = hi = its pin,
        so every method that keeps to the bounds keeps to the pins."""
        if "b" not in self._cache:
            lo, hi = self.free_bounds
            lo, hi = lo.copy(), hi.copy()
            for i, off in self.pins:
                if not 0 <= i < self.n:
                    raise InputError(f"pin at vertex {i}: the track has vertices 0..{self.n - 1}")
                if not lo[i] - 1e-9 <= off <= hi[i] + 1e-9:
                    raise InputError(f"pin at s = {self.track.s_m[i]:.1f} m: offset {off:.3f} m "
                                     f"is off the track for this car (allowed {lo[i]:.3f} .. "
                                     f"{hi[i]:.3f} m)")
                lo[i] = hi[i] = off
            self._cache["b"] = (lo, hi)
        return self._cache["b"]

    @property
    def free_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The track's bounds (5.3) inside the corridor, without the pins; a vertex where the
        corridor leaves the car no room is a one-line error naming it."""
        lo, hi = self.track.bounds(self.vehicle.width_m)
        if self.corridor is None:
            return lo, hi
        c_lo, c_hi = (np.asarray(c, dtype=np.float64) for c in self.corridor)
        if c_lo.shape != (self.n,) or c_hi.shape != (self.n,):
            raise InputError(f"corridor: needs {self.n} lower and upper offsets, got "
                             f"{c_lo.shape[0] if c_lo.ndim else 0} and "
                             f"{c_hi.shape[0] if c_hi.ndim else 0}")
        if np.isnan(c_lo).any() or np.isnan(c_hi).any():
            raise InputError("corridor: an offset is NaN (use -inf or inf for no bound)")
        in_lo, in_hi = np.maximum(lo, c_lo), np.minimum(hi, c_hi)
        bad = np.flatnonzero(in_lo > in_hi)
        if len(bad):
            i = int(bad[0])
            raise InputError(f"corridor: at vertex {i} (s = {self.track.s_m[i]:.0f} m) its "
                             f"offsets {c_lo[i]:.2f} .. {c_hi[i]:.2f} m leave the car no room "
                             f"on the track ({lo[i]:.2f} .. {hi[i]:.2f} m)")
        return in_lo, in_hi

    def centre_offsets(self) -> np.ndarray:
        """The methods' default start: the centre line, moved onto the track where the car
        would not fit (`Track.centerline_offsets`) and into the corridor."""
        lo, hi = self.free_bounds
        return np.clip(self.track.centerline_offsets(self.vehicle.width_m), lo, hi)

    @property
    def kernel_args(self) -> KernelArgs:
        """The numba kernels' arguments for this problem, by name."""
        if "k" not in self._cache:
            v = self.vehicle
            self._cache["k"] = KernelArgs(objective_id(self.objective), self.track.closed,
                                          mu_array(v, self.n, self.track.mu_scale),
                                          v.k_downforce, v.k_drag, v.power_per_mass,
                                          MODE_ID[self.mode], model_table(v, self.model),
                                          road_rows(self.track))
        return self._cache["k"]

    def clip(self, offsets: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds
        return np.clip(np.asarray(offsets, dtype=np.float64), lo, hi)

    def points(self, offsets: np.ndarray) -> np.ndarray:
        return self.track.points(offsets)

    def evaluate(self, offsets: np.ndarray) -> float:
        """The objective of the line with these offsets."""
        a = self.kernel_args
        return float(objective_kernel(np.ascontiguousarray(self.points(offsets)), a.obj, a.mu,
                                      a.kdf, a.kd, a.pm, a.mode, a.env, a.road))

    def coarsen(self) -> tuple[LineProblem, np.ndarray]:
        """The problem on every other vertex (the resolution scheme, 5.10) and their indices."""
        idx = np.arange(0, self.n, 2)
        if not self.track.closed and idx[-1] != self.n - 1:
            idx = np.append(idx, self.n - 1)  # an open line keeps both of its ends
        where = {int(v): k for k, v in enumerate(idx)}
        pins = tuple((where[i], off) for i, off in self.pins if i in where)
        corridor = (None if self.corridor is None
                    else tuple(np.asarray(c, dtype=np.float64)[idx] for c in self.corridor))
        return LineProblem(self.track.take(idx), self.vehicle, self.objective, self.mode,
                           pins, self.model, corridor), idx
