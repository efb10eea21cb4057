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
            lo, hi = self.track.bounds(self.vehicle.width_m)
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
        return LineProblem(self.track.take(idx), self.vehicle, self.objective, self.mode,
                           pins, self.model), idx
