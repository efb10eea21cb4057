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

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ..errors import InputError
from ..laptime import LapResult, lap_time
from ..track import Track, offsets_from_line, place_stations
from ..vehicle import Vehicle
from . import curvature, genetic, linear, mintime, spring
from .problem import LineProblem

METHODS = ("linear", "ga", "mintime", "mincurv", "shortest", "spring", "nlp")
_OPTIONS = {
    "linear": {"step_m", "min_step_m", "fine_step_m", "levels", "min_points", "warm_start",
               "max_sweeps", "sweep_tol", "incremental"},
    "ga": {"population", "generations"},
    "mintime": {"levels", "min_points", "memory", "precondition", "schedule", "coarse_schedule"},
    "mincurv": {"iterations", "relinearise", "tol_m"},
    "shortest": {"iterations", "tol_m"},
    "spring": {"iterations", "stiffness", "damping"},
    "nlp": {"max_iter", "tol", "print_level"},
}
_CURVATURE_FAMILY = {"mincurv": curvature.run_mincurv, "shortest": curvature.run_shortest,
                     "spring": spring.run}


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """An optimized line and its figures."""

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

    @property
    def time_s(self) -> float:
        return self.lap.time_s

    def summary(self) -> dict[str, Any]:
        return {
            "track": self.track.name,
            "vehicle": self.vehicle.name,
            "method": self.method,
            "objective": self.objective,
            "mode": self.lap.mode,
            "lap_time_s": self.lap.time_s,
            "length_m": self.lap.length_m,
            "v_max_mps": self.lap.v_max_mps,
            "v_min_mps": self.lap.v_min_mps,
            "objective_value": self.objective_value,
            "runtime_s": self.runtime_s,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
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


def optimize(track: Track, vehicle: Vehicle, *, method: str = "mintime",
             objective: str = "time", init: str | np.ndarray | None = None,
             mode: str = "flying", seed: int = 0, progress: bool = False,
             pins: Sequence[tuple[float, float]] = (), **options: Any) -> OptimizeResult:
    """Find the line that minimises `objective` for `vehicle` on `track`.

    method: 'mintime' (the default; options levels, min_points, memory, precondition, schedule,
    coarse_schedule; lap time only), 'linear' (options step_m, min_step_m, fine_step_m, levels,
    min_points, warm_start, max_sweeps, sweep_tol, incremental), 'ga' (population,
    generations; seed), 'mincurv' (iterations, relinearise, tol_m),
    'shortest' (iterations, tol_m), 'spring' (iterations, stiffness, damping) or 'nlp'
    (max_iter, tol, print_level). init: None or
    'centerline' (the centre line), offsets, or line points. mode: 'flying', 'standing' or
    'open'. pins: (s_m, offset_m) pairs the line must pass through (the patent's feature):
    the nearest vertex is moved to each station, and the result's track is that track."""
    if method not in METHODS:
        raise InputError(f"unknown method '{method}' (methods: {', '.join(METHODS)})")
    unknown = sorted(set(options) - _OPTIONS[method])
    if unknown:
        raise InputError(f"method '{method}' has no option '{unknown[0]}' (options: "
                         f"{', '.join(sorted(_OPTIONS[method]))})")
    if method == "ga":
        pop, gens = options.get("population", 50), options.get("generations", 100)
        ints = (int, np.integer)
        if not (isinstance(pop, ints) and pop >= 2 and isinstance(gens, ints) and gens >= 0):
            raise InputError(f"ga: population must be an integer >= 2 and generations >= 0, "
                             f"got {pop} and {gens}")
    pin_list = tuple(pins)
    if pin_list:
        stations = np.array([float(st) for st, _ in pin_list])
        track, where = place_stations(track, stations)
        pin_list = tuple((int(i), float(off)) for i, (_, off) in zip(where, pin_list,
                                                                      strict=True))
    problem = LineProblem(track, vehicle, objective, mode, pin_list)
    start = initial_offsets(track, vehicle, init)
    t0 = time.perf_counter()
    unit = {"linear": " sweep", "ga": " gen", "mintime": " stage"}.get(method, " step")
    bar = tqdm(disable=not progress, leave=False, unit=unit, dynamic_ncols=True)
    try:
        if method == "linear":
            res = _linear(problem, start, bar, **options)
            history = ()
        elif method == "mintime":
            def stage(info: dict) -> None:
                bar.update(1)
                bar.set_postfix_str(f"level {info['levels'] - info['level']}/{info['levels']} "
                                    f"eps {info['eps']:g} time {info['value']:.6g}",
                                    refresh=False)

            res = mintime.run(problem, start, callback=stage, **options)
            history = ()
        elif method == "nlp":
            res = _nlp(problem, start, **options)
            history = ()
        elif method in _CURVATURE_FAMILY:
            res = _CURVATURE_FAMILY[method](problem, start, **options)
            history = ()
        else:
            bar.total = options.get("generations", 100)

            def cb(info: dict) -> None:
                bar.update(1)
                bar.set_postfix_str(f"best {info['value']:.6g}", refresh=False)

            res = genetic.run(problem, start, seed=seed, callback=cb, **options)
            history = tuple(res["history"])
    finally:
        bar.close()
    runtime = time.perf_counter() - t0
    offsets = res["offsets"]
    points = track.points(offsets)
    lap = lap_time(points, vehicle, mode=mode, mu_scale=track.mu_scale)
    return OptimizeResult(track, vehicle, method, objective, offsets, points, lap,
                          problem.evaluate(offsets), runtime, int(res["evaluations"]),
                          int(res.get("sweeps", res.get("generations", res.get("iterations", 0)))),
                          history)


def _nlp(problem: LineProblem, start: np.ndarray | None, **options: Any) -> dict:
    """The NLP reference (optional extra racingline[nlp]), by default started from mintime's
    line (IPOPT converges far more often from there than from the centre line); an IPOPT run
    that does not end better than its start line (say, at its iteration limit) returns the
    start line."""
    from . import nlp

    init = start if start is not None else mintime.run(problem)["offsets"]
    res = nlp.run_isolated(problem, init, **options)
    start_value = problem.evaluate(problem.clip(init))
    if start_value < res["value"]:
        res = {**res, "offsets": problem.clip(init), "value": start_value}
    return res


def _linear(problem: LineProblem, start: np.ndarray | None, bar: tqdm, *,
            warm_start: str | tuple[str, ...] | None = ("curvature", "angles"),
            levels: int | None = None, **options: Any) -> dict:
    """The linear algorithm. For the time objective without a start line, by default: the
    curvature and the angle objectives first (with the resolution scheme), then time at full
    resolution from each of their lines, keeping the faster; per-vertex moves on time alone
    stall near the centre line (the thesis's 5.4.1 remark), while these lines are close to
    fast ones. The result is never slower than the centre line."""

    def cb(info: dict) -> None:
        bar.update(1)
        bar.set_postfix_str(f"{info['objective']}, level {info['levels'] - info['level']}/"
                            f"{info['levels']} "
                            f"step {info['step_m']:.3g} m value {info['value']:.6g}",
                            refresh=False)

    if problem.objective != "time" or start is not None or not warm_start:
        init = start if start is not None else problem.track.centerline_offsets(
            problem.vehicle.width_m)
        return linear.run(problem, init, levels=levels, callback=cb, **options)
    names = (warm_start,) if isinstance(warm_start, str) else tuple(warm_start)
    for name in names:
        if name not in ("curvature", "length", "angles"):
            raise InputError(f"unknown warm_start '{name}' (curvature, length, angles)")
    centre = problem.track.centerline_offsets(problem.vehicle.width_m)
    best: dict | None = None
    evals = sweeps = 0
    for name in names:
        pre = LineProblem(problem.track, problem.vehicle, name, problem.mode, problem.pins)
        first = linear.run(pre, centre, levels=levels, callback=cb, **options)
        res = linear.run(problem, first["offsets"], levels=0 if levels is None else levels,
                         callback=cb, **options)
        evals += first["evaluations"] + res["evaluations"]
        sweeps += first["sweeps"] + res["sweeps"]
        if best is None or res["value"] < best["value"]:
            best = res
    assert best is not None
    if problem.evaluate(centre) < best["value"]:
        res = linear.run(problem, centre, levels=levels, callback=cb, **options)
        evals += res["evaluations"]
        sweeps += res["sweeps"]
        if res["value"] < best["value"]:
            best = res
    return {**best, "evaluations": evals, "sweeps": sweeps}


__all__ = ["METHODS", "LineProblem", "OptimizeResult", "optimize"]
