"""One entry point, `optimize`, for every line optimizer (methods by name, as scipy.optimize).

Methods: "mintime" (the default: exact gradients of the estimate, smoothing continuation,
coarse to fine, projected L-BFGS; every lap mode), "linear" (the thesis's coordinate search,
5.4.1, with the resolution scheme 5.10), "ga" (its genetic algorithm, 5.4.2), and the curvature
family of the prior art: "mincurv" (minimum curvature as a QP, Heilmeier et al. 2019,
optionally iterated), "shortest" (shortest path as a QP) and "spring" (Vamos's chain of masses
on springs); "nlp" is the direct-transcription reference on IPOPT (the optional extra
racingline[nlp]). Every result is re-evaluated with the lap-time estimate on exactly the line
it returns, so its `time_s` is the time of that line.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..laptime import LapResult, lap_time
from ..road import road_of
from ..track import Track, offsets_from_line, place_stations
from ..vehicle import Vehicle
from . import curvature, genetic, linear, mintime, nlp, registry, spring
from .problem import LineProblem
from .result import FAILED, LIMIT, SUCCESS, MethodResult, Progress, ProgressCallback

#: the methods' names, in the registry's order
METHODS = registry.names()


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """An optimized line and its figures; `status` (0: success, as scipy.optimize's) and
    `message` say how the method ended (IPOPT's return status, a fallback to the start line,
    why a search stopped); `history` is the method's figure per iteration (the GA's best
    objective per generation, mincurv's sum kappa^2 per QP), empty where it has none."""

    track: Track
    vehicle: Vehicle
    method: str
    objective: str
    offsets: np.ndarray
    points: np.ndarray
    lap: LapResult
    objective_value: float
    runtime_s: float
    evaluations: int
    iterations: int
    history: tuple[float, ...] = field(default=())
    status: int = SUCCESS
    message: str = ""
    #: the method's own figures (`MethodResult.info`): mintime's `smoothed` (eps, offsets),
    #: its full level's line at its last smoothed stage, where `racingline.sensitivity` takes
    #: its derivatives
    info: Any = field(default_factory=dict)

    @property
    def time_s(self) -> float:
        return self.lap.time_s

    @property
    def success(self) -> bool:
        return self.status == SUCCESS

    def summary(self) -> dict[str, Any]:
        return {
            "track": self.track.name,
            "vehicle": self.vehicle.name,
            "method": self.method,
            "objective": self.objective,
            "mode": self.lap.mode,
            "model": self.lap.model,
            "lap_time_s": self.lap.time_s,
            "length_m": self.lap.length_m,
            "v_max_mps": self.lap.v_max_mps,
            "v_min_mps": self.lap.v_min_mps,
            "objective_value": self.objective_value,
            "runtime_s": self.runtime_s,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "status": self.status,
            "message": self.message,
            "points": int(self.track.n),
            "vehicle_properties": self.vehicle.to_dict(),
        }


def initial_offsets(track: Track, vehicle: Vehicle,
                    init: str | np.ndarray | None) -> np.ndarray | None:
    """None for the method's own start, or offsets from 'centerline', an (n,) array of offsets
    or an (m, 2) array of line points (projected onto the vertices' normals)."""
    if init is None:
        return None
    if isinstance(init, str):
        if init in ("centerline", "centreline", "center", "centre"):
            return track.centerline_offsets(vehicle.width_m)
        raise InputError(f"unknown init '{init}' (use 'centerline' or a line)")
    arr = np.asarray(init, dtype=np.float64)
    if arr.ndim == 1:
        if arr.shape != (track.n,):
            raise InputError(f"init: needs {track.n} offsets, got {arr.shape[0]}")
        return arr
    return offsets_from_line(track, arr, "init line")


class _Relay:
    """Hands a method's Progress events on to the caller's callback, numbered (`step`), with
    the method's name and unit; a first event before the run and a last one (`done`) after it,
    however it ends."""

    def __init__(self, method: registry.Method, callback: ProgressCallback) -> None:
        self.method = method
        self.callback = callback
        self.step = 0

    def _send(self, event: Progress) -> None:
        self.callback(dataclasses.replace(event, method=self.method.name, step=self.step,
                                          unit=self.method.unit))

    def __call__(self, event: Progress) -> None:
        self.step += 1
        self._send(event)

    def start(self) -> None:
        self._send(Progress(self.method.name, "start", None, 0.0))

    def finish(self, res: MethodResult | None) -> None:
        if res is None:
            self._send(Progress(self.method.name, "stopped", None, None, done=True))
        else:
            self._send(Progress(self.method.name, res.message or "done", res.value, 1.0,
                                done=True))


def optimize(track: Track, vehicle: Vehicle, *, method: str = "mintime",
             objective: str = "time", init: str | np.ndarray | None = None,
             mode: str = "flying", seed: int = 0, pins: Sequence[tuple[float, float]] = (),
             callback: ProgressCallback | None = None, model: str = "point-mass",
             corridor: tuple[np.ndarray, np.ndarray] | None = None,
             **options: Any) -> OptimizeResult:
    """Find the line that minimises `objective` for `vehicle` on `track`.

    model: the lap-time model the line is fastest for and timed with, "point-mass" (the
    thesis's, the default) or "car" (the car's own envelope, `racingline.envelope`).

    method: 'mintime' (the default; options levels, min_points, memory, precondition, schedule,
    coarse_schedule; lap time only), 'linear' (options step_m, min_step_m, fine_step_m, levels,
    min_points, warm_start, max_sweeps, sweep_tol, incremental), 'ga' (population,
    generations; seed), 'mincurv' (iterations, relinearise, tol_m),
    'shortest' (iterations, tol_m), 'spring' (iterations, stiffness, damping) or 'nlp'
    (max_iter, tol, print_level and IPOPT's other settings of nlp.run); each method's options
    are its run's keywords (`registry.get(method).options`). init: None or
    'centerline' (the centre line), offsets, or line points. mode: 'flying', 'standing' or
    'open'. pins: (s_m, offset_m) pairs the line must pass through (the patent's feature):
    the nearest vertex is moved to each station, and the result's track is that track.
    corridor: (lo_m, hi_m), the lowest and highest offset at each vertex (-inf, inf: no bound):
    the line is the fastest inside them as well as on the track (a pass line beside another
    car, `racingline.passing`).
    callback: gets a `Progress` event before the run, at each of the method's steps, and a
    last one with done=True (racingline.console shows them as a progress bar)."""
    spec = registry.get(method)
    spec.check(options)
    pin_list = tuple(pins)
    if pin_list:
        stations = np.array([float(st) for st, _ in pin_list])
        track, where = place_stations(track, stations)
        pin_list = tuple((int(i), float(off)) for i, (_, off) in zip(where, pin_list,
                                                                      strict=True))
    problem = LineProblem(track, vehicle, objective, mode, pin_list, model, corridor)
    start = initial_offsets(track, vehicle, init)
    relay = None if callback is None else _Relay(spec, callback)
    seeded = {"seed": seed} if spec.seeded else {}
    t0 = time.perf_counter()
    res = None
    if relay is not None:
        relay.start()
    try:
        res = spec.run(problem, start, callback=relay, **seeded, **options)
    finally:
        if relay is not None:
            relay.finish(res)
    runtime = time.perf_counter() - t0
    offsets = res.offsets
    points = track.points(offsets)
    lap = lap_time(points, vehicle, mode=mode, mu_scale=track.mu_scale, model=model,
                   road=road_of(track))
    return OptimizeResult(track, vehicle, method, objective, offsets, points, lap,
                          problem.evaluate(offsets), runtime, int(res.evaluations),
                          int(res.iterations), tuple(res.history), int(res.status),
                          res.message, dict(res.info))


__all__ = ["FAILED", "LIMIT", "METHODS", "SUCCESS", "LineProblem", "MethodResult",
           "OptimizeResult", "Progress", "ProgressCallback", "curvature", "genetic", "linear",
           "mintime", "nlp", "optimize", "registry", "spring"]
