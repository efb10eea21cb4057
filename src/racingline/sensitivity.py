"""Lap-time sensitivities: what 10 kg, 10 kW, more wing or more grip is worth on a track.

`sensitivity` gives the derivative of the OPTIMAL lap time T* by each of the thesis's vehicle
figures (the keys of `racingline.vehicle.Vehicle` but its name), at the optimal line of the
point-mass estimate, per lap and per corner; `line_sensitivity` the same at a line held fixed.

How: by the passes' adjoint, not by finite differences of re-optimized lines (which cost two
optimizations a figure and carry the optimizer's own noise):

- The vehicle enters the estimate only through mu (the friction circle mu (g + k_df v^2),
  2.13, 2.15), k_df = rho S c_df / (2 m) (2.12), k_d = rho S c_d / (2 m) (2.9, 2.11) and
  P / m (the drive, 5.4). `optimize.gradient.time_and_gradient`'s reverse sweep through the
  forward and backward passes (2.15-2.17, 3.3) and the time sum (5.5, 5.6) also gives the
  time's derivatives by these four numbers at a fixed line, per vertex (the share of each step
  taken at that vertex), in one value-and-gradient call; the chain rule takes them to the
  seven figures (mass enters k_df, k_d and P/m; the frontal area k_df and k_d; ...).
- Envelope theorem: at the optimum the line's own change contributes nothing to first order
  (the gradient by the free offsets is zero), so dT*/dp is the partial at the line held fixed,
  except through bounds that move with p. The offsets are bounded by the track's edges less
  the car's half width (5.3, `Track.bounds`: lo = -(w_right - W/2), hi = w_left - W/2, cos of
  the banking of them on a banked track), so dT*/dW is the sum, over the offsets at a bound
  with the gradient pushing outwards (the KKT multipliers are those gradient components), of
  the gradient times d(bound)/dW = +-cos(banking)/2 (`width_shares`). No other figure moves a
  bound.
- At the estimate's own optimum that theorem is not enough: the estimate is only piecewise
  smooth (each pass takes a min) and its optimum lies where branches cross (mintime's line on
  club/gt has a gradient of up to 40 s/m at free offsets), where the multipliers are not
  unique. At mintime's line the width's multiplier sum came out +35 % (club/gt) to +138 %
  (Spa/road) off re-optimized differences, the others within 2.5 %. So the figures are taken
  at the optimum of the smoothed estimate (mintime's soft minima at eps = 0.01, its last
  smoothed stage: mintime's own line at the end of that stage, which its result keeps, so
  that this costs one value-and-gradient after the optimization; for another method's line
  300 iterations of mintime's L-BFGS from it, 50-150 ms), whose
  derivatives are those of a smooth problem; the width's is the gradient along the motion
  that keeps each offset's share of the room between its bounds (the multiplier formula where
  the free gradient is zero, plus what is left of it). There every figure agreed with
  re-optimized differences within 2 % on club/gt and oval/formula (all seven) and the width's
  on Budapest/gt, Spa/road, Monza/formula and Zandvoort/road (bench/bench_sensitivity.py for
  the 13 x 3 cases). eps = 0 gives the estimate's own derivatives at the line as given
  (exact: test_sensitivity checks them against differences at a fixed line to 5e-5).

Per corner: the lap is cut into the sectors of `report.timing.corners` (the stretches of the
centre line that turn at least 20 degrees tighter than 300 m, each sector from the top speed
before the corner to the one after it on this lap, so that the sectors tile the lap), and each
figure's per-vertex shares are summed over each sector: what the figure is worth where it acts
(more power in T3's sector alone would gain that), which says which corners gain from power and
which from grip. Closed tracks only (an open stage has none).

Under the car model (model="car", the car's own g-g-V envelope, `racingline.envelope`) the
same theorem holds, but the envelope's tables are built from the figures by the model's own
fixed points (no adjoint through them): so there each figure's partial at the line held fixed
is a central difference of the line's time over one natural step either side (`STEPS`), the
envelope rebuilt for each (about 0.2 s a build: some 10 s for the 7 figures and the 26
`[dynamics]` keys the envelope reads, `DYNAMICS_STEPS`), its per-vertex shares the
difference of each step's time; the width's is `width_shares` of the car model's gradient at
mintime's smoothed stage, as for the point mass. A key whose 0 means "not in use" (`tyre_mu`
0: the vehicle's mu...) is left out while it is 0. bench/bench_sensitivity.py --model car
checks them against re-optimized differences.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from .dynamics import dynamics_for
from .errors import InputError
from .laptime import MODELS, lap_time
from .optimize import OptimizeResult, Progress, ProgressCallback, optimize
from .optimize.gradient import PARAMETERS, TimeGradient, TimeMinimizer
from .optimize.mintime import PRECONDITION
from .optimize.problem import LineProblem
from .report.timing import Corner, corners
from .road import road_of
from .track import Track
from .vehicle import RHO, Vehicle

#: the figures differentiated (the Vehicle's keys but its name), in the table's order
KEYS = ("width_m", "mass_kg", "mu", "power_kw", "frontal_area_m2", "drag_coefficient",
        "downforce_coefficient")
#: each figure's natural step (its unit: the key's suffix; mu, c_d and c_df have none)
STEPS = {"width_m": 0.1, "mass_kg": 10.0, "mu": 0.01, "power_kw": 10.0,
         "frontal_area_m2": 0.1, "drag_coefficient": 0.1, "downforce_coefficient": 0.1}
UNITS = {"width_m": "m", "mass_kg": "kg", "mu": "", "power_kw": "kW", "frontal_area_m2": "m^2",
         "drag_coefficient": "", "downforce_coefficient": ""}
#: the car model's `[dynamics]` keys that its envelope reads (`racingline.dynamics.Dynamics`),
#: each with its natural step; their units are their names' suffixes
DYNAMICS_STEPS = {
    "wheelbase_m": 0.1, "cg_height_m": 0.01, "front_weight_fraction": 0.01,
    "aero_front_fraction": 0.01, "track_width_m": 0.1, "roll_stiffness_front_fraction": 0.01,
    "roll_centre_height_m": 0.01, "tyre_mu": 0.01, "aero_downforce_coefficient": 0.1,
    "tyre_b": 1.0, "tyre_b_rear": 1.0, "tyre_load_sensitivity": 0.01, "tyre_c": 0.1,
    "tyre_e": 0.1, "tyre_load_factor_min": 0.01, "tyre_load_factor_max": 0.01,
    "tyre_operating_load_n": 100.0, "differential_bias_ratio": 0.1, "final_drive": 0.1,
    "wheel_radius_m": 0.01, "shift_up_rpm": 100.0, "shift_down_rpm": 100.0,
    "shift_time_s": 0.01, "shift_down_margin_mps": 1.0, "brake_force_n": 1000.0,
    "brake_front_fraction": 0.01}
#: keys whose 0 means "not in use" (the vehicle's figure, TORCS's own rule, off)
ZERO_OFF = ("tyre_mu", "aero_downforce_coefficient", "tyre_operating_load_n",
            "shift_down_margin_mps")
STEPS.update(DYNAMICS_STEPS)
UNITS.update({k: {"m": "m", "n": "N", "rpm": "rpm", "s": "s", "mps": "m/s"}.get(
    k.rsplit("_", 1)[-1], "") for k in DYNAMICS_STEPS})
#: the figures differentiated under the car model: the thesis's and the envelope's
CAR_KEYS = KEYS + tuple(DYNAMICS_STEPS)
#: an offset this close to its bound (m) is at it
AT_BOUND_M = 1e-6
#: the smoothing (mintime's last smoothed stage) the optimal line's figures are taken at, and
#: the L-BFGS iterations (and memory, mintime's) that converge the line to its optimum
SMOOTHING = 0.01
POLISH_ITERATIONS = 300
POLISH_MEMORY = 40


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """The lap time's derivatives by the vehicle's figures at one line.

    `derivative[key]`: dT/d key in SI (s per kg, per kW, per m, per unit of mu...), of the
    optimal time (`line` "optimal") or of the time of the line held fixed ("fixed": the width
    then 0, the line does not move); `per_vertex[key]` (n,): each vertex's share of it (its sum
    is the derivative); `corners` and `per_corner_s[key]` (one value per corner): the
    seconds per natural step (`STEPS`) in each corner's sector; `active_bounds`: the offsets at
    a bound that the car's width pushes; `status`, `message`: as scipy's (0 success; the
    optimization's own where there is one)."""

    track: Track
    vehicle: Vehicle
    mode: str
    line: str
    time_s: float
    derivative: dict[str, float]
    per_vertex: dict[str, np.ndarray]
    corners: tuple[Corner, ...]
    per_corner_s: dict[str, np.ndarray]
    active_bounds: int = 0
    status: int = 0
    message: str = ""
    model: str = "point-mass"
    keys: tuple[str, ...] = KEYS  # the figures differentiated, in the table's order

    @property
    def per_step_s(self) -> dict[str, float]:
        """Seconds of lap time per natural step of each figure (`STEPS`)."""
        return {k: self.derivative[k] * STEPS[k] for k in self.keys}

    def rows(self) -> list[dict[str, Any]]:
        """One row per figure: key, dT/d key (SI), unit, step, seconds per step."""
        return [{"key": k, "derivative": self.derivative[k], "unit": UNITS[k],
                 "step": STEPS[k], "step_label": step_label(k),
                 "s_per_step": self.per_step_s[k]} for k in self.keys]

    def to_dict(self, per_vertex: bool = False) -> dict[str, Any]:
        """A JSON-ready mapping (with each vertex's shares where `per_vertex`)."""
        out: dict[str, Any] = {
            "track": self.track.name, "vehicle": self.vehicle.name, "mode": self.mode,
            "model": self.model,
            "line": self.line, "lap_time_s": self.time_s, "status": self.status,
            "message": self.message, "active_bounds": self.active_bounds,
            "parameters": self.rows(),
            "corners": [{"name": c.name, "direction": c.direction,
                         "sector_start_m": c.sector_start_m, "sector_end_m": c.sector_end_m,
                         "s_per_step": {k: float(self.per_corner_s[k][i])
                                        for k in self.keys}}
                        for i, c in enumerate(self.corners)],
        }
        if per_vertex:
            out["per_vertex"] = {k: self.per_vertex[k].tolist() for k in self.keys}
        return out


def step_label(key: str) -> str:
    """'10 kg', '0.01' ...: the natural step of a figure with its unit."""
    unit = UNITS[key]
    return f"{STEPS[key]:g} {unit}".rstrip()


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise InputError(f"sensitivity: unknown model '{model}' (models: {', '.join(MODELS)})")


def _shares(vehicle: Vehicle, mu: np.ndarray, gpar: np.ndarray) -> dict[str, np.ndarray]:
    """Each figure's per-vertex share of dT/d figure from the kernel's adjoints of (mu_i,
    k_df, k_d, P/m) (`PARAMETERS`), by the chain rule (2.9, 2.12, 5.4); the width's left 0."""
    g = dict(zip(PARAMETERS, gpar, strict=True))
    m = vehicle.mass_kg
    c = RHO / (2.0 * m)  # k = c S c_x
    kdf, kd, pm = vehicle.k_downforce, vehicle.k_drag, vehicle.power_per_mass
    return {
        "width_m": np.zeros(gpar.shape[1]),
        "mass_kg": -(g["k_downforce"] * kdf + g["k_drag"] * kd + g["power_per_mass"] * pm) / m,
        "mu": g["mu"] * mu / vehicle.mu,  # mu_i = mu * the track's scale at i
        "power_kw": g["power_per_mass"] * 1000.0 / m,
        "frontal_area_m2": c * (g["k_downforce"] * vehicle.downforce_coefficient
                                + g["k_drag"] * vehicle.drag_coefficient),
        "drag_coefficient": g["k_drag"] * c * vehicle.frontal_area_m2,
        "downforce_coefficient": g["k_downforce"] * c * vehicle.frontal_area_m2,
    }


def _per_corner(track: Track, v_mps: np.ndarray, shares: dict[str, np.ndarray],
                keys: tuple[str, ...] = KEYS) -> tuple[tuple[Corner, ...], dict[str, np.ndarray]]:
    """The corners' sectors (`report.timing.corners` on this lap's speeds) and each figure's
    seconds per step summed over each; none on an open stage."""
    found = tuple(corners(track, v_mps)) if track.closed else ()
    s = track.s_m
    out = {key: np.empty(len(found)) for key in keys}
    for i, c in enumerate(found):
        a, b = c.sector_start_m, c.sector_end_m
        inside = (s >= a) & (s < b) if a < b else (s >= a) | (s < b)
        for key in keys:
            out[key][i] = float(shares[key][inside].sum()) * STEPS[key]
    return found, out


def _evaluate(track: Track, vehicle: Vehicle, offsets: np.ndarray, mode: str,
              eps: float = 0.0, model: str = "point-mass",
              callback: ProgressCallback | None = None
              ) -> tuple[float, np.ndarray, dict[str, np.ndarray]]:
    """The line's (smoothed) time, its gradient by the offsets and the figures' per-vertex
    shares (under the car model, `_car_shares`: the width's left 0)."""
    problem = LineProblem(track, vehicle, mode=mode, model=model)
    offsets = np.ascontiguousarray(offsets, dtype=np.float64)
    if offsets.shape != (track.n,):
        raise InputError(f"sensitivity: needs {track.n} offsets, got shape {offsets.shape}")
    if model == "car":
        t, grad = TimeGradient(problem)(offsets, eps)
        return t, grad, _car_shares(track, vehicle, offsets, mode, callback)
    t, grad, gpar = TimeGradient(problem).with_parameters(offsets, eps)
    if not np.isfinite(gpar).all():
        raise InputError("sensitivity: the lap time's derivatives are not finite on this line")
    return t, grad, _shares(vehicle, problem.kernel_args.mu, gpar)


def car_keys(vehicle: Vehicle) -> tuple[str, ...]:
    """The figures differentiated under the car model for this vehicle: `CAR_KEYS` less the
    keys of `ZERO_OFF` that are 0 (not in use) in its dynamics and those no step either side
    leaves a valid car (the tyres' load factors, both 1: no load sensitivity)."""
    d = dynamics_for(vehicle)
    return tuple(k for k in CAR_KEYS if k == "width_m" or not (
        (k in ZERO_OFF and getattr(d, k) == 0.0) or not _sides(vehicle, k)))


def figure(vehicle: Vehicle, key: str) -> float:
    """The vehicle's value of a thesis key or a `[dynamics]` key."""
    return getattr(vehicle, key) if key in KEYS else getattr(dynamics_for(vehicle), key)


def vary(vehicle: Vehicle, key: str, value: float) -> Vehicle:
    """The vehicle with one figure, a thesis key or a `[dynamics]` key, at `value` (an
    InputError where that is not a valid car: a fraction past 1...)."""
    if key in KEYS:
        return vehicle.replace(**{key: value})
    if key not in DYNAMICS_STEPS:
        raise InputError(f"sensitivity: unknown figure '{key}' (figures: {', '.join(CAR_KEYS)})")
    try:
        d = dataclasses.replace(dynamics_for(vehicle), **{key: value})
    except ValueError as err:
        raise InputError(f"sensitivity: {key} = {value:g}: {err}") from None
    return vehicle.replace(dynamics=d)


def _sides(vehicle: Vehicle, key: str) -> list[tuple[float, Vehicle]]:
    """(step, the vehicle with the figure one natural step up or down) for each side that
    is a valid car."""
    x, h = figure(vehicle, key), STEPS[key]
    out = []
    for step in (h, -h):
        try:
            out.append((step, vary(vehicle, key, x + step)))
        except InputError:
            pass
    return out


def _step_times(track: Track, vehicle: Vehicle, offsets: np.ndarray, mode: str) -> np.ndarray:
    """The car model's time of each step of the line, from each vertex to the next (the
    estimate's own, unsmoothed; on an open stage the last vertex's is 0)."""
    lap = lap_time(track.points(offsets), vehicle, mode=mode, mu_scale=track.mu_scale,
                   road=road_of(track), model="car")
    return np.diff(np.append(lap.t_s, lap.time_s if track.closed else lap.t_s[-1]))


def _car_shares(track: Track, vehicle: Vehicle, offsets: np.ndarray, mode: str,
                callback: ProgressCallback | None = None) -> dict[str, np.ndarray]:
    """Each figure's per-vertex share of dT/d figure under the car model at a fixed line: the
    central difference of each step's time over one natural step either side (the envelope
    rebuilt for each; one-sided where one side is not a valid car)."""
    out = {"width_m": np.zeros(track.n)}
    keys = car_keys(vehicle)[1:]
    for i, key in enumerate(keys):
        if callback is not None:
            callback(Progress("sensitivity", key, fraction=i / len(keys), step=i + 1,
                              unit="figure"))
        sides = _sides(vehicle, key)
        times = [_step_times(track, v, offsets, mode) for _step, v in sides]
        if len(sides) == 2:
            out[key] = (times[0] - times[1]) / (2.0 * STEPS[key])
        else:
            out[key] = (times[0] - _step_times(track, vehicle, offsets, mode)) / sides[0][0]
    if callback is not None:
        callback(Progress("sensitivity", "done", fraction=1.0, step=len(keys) + 1,
                          unit="figure", done=True))
    return out


def _result(track: Track, vehicle: Vehicle, offsets: np.ndarray, mode: str, line: str,
            t: float, shares: dict[str, np.ndarray], active: int, status: int,
            message: str, model: str = "point-mass") -> Sensitivity:
    keys = tuple(shares)  # the figures differentiated, in the table's order
    lap = lap_time(track.points(offsets), vehicle, mode=mode, mu_scale=track.mu_scale,
                   road=road_of(track), model=model)
    found, per_corner = _per_corner(track, lap.v_mps, shares, keys)
    derivative = {k: float(shares[k].sum()) for k in keys}
    return Sensitivity(track, vehicle, mode, line, t, derivative, shares, found, per_corner,
                       active, status, message, model, keys)


def line_sensitivity(track: Track, vehicle: Vehicle, offsets: np.ndarray, *,
                     mode: str = "flying", model: str = "point-mass") -> Sensitivity:
    """The derivatives of the lap time of the line with these offsets (one per vertex, along
    the normals, 5.2), held fixed, by the vehicle's figures (the width's: 0, as the line does
    not move); `mode` "flying", "standing" or "open". A flat track or a 3-D one (`road`).
    model: "point-mass" (the passes' adjoint) or "car" (central differences of the car
    model's time, the `[dynamics]` keys included: `CAR_KEYS`)."""
    _check_model(model)
    t, _grad, shares = _evaluate(track, vehicle, offsets, mode, model=model)
    return _result(track, vehicle, offsets, mode, "fixed", t, shares, 0, 0, "the line held "
                   "fixed", model)


def width_shares(track: Track, vehicle: Vehicle, offsets: np.ndarray, grad: np.ndarray
                 ) -> tuple[np.ndarray, int]:
    """Each vertex's share of dT*/dW (the car's width W) at an optimal line with gradient
    `grad`: grad_i times d o_i/dW = cos(banking_i) (1/2 - s_i) for the line that keeps each
    offset's share s_i = (o_i - lo_i) / (hi_i - lo_i) of the room the bounds leave (5.3,
    `Track.bounds`: d lo/dW = -d hi/dW = cos(banking) / 2). At an offset on a bound that is
    the KKT multiplier times the bound's motion; at a free one, where a converged smooth
    optimum has grad_i = 0, it adds what the line's not quite zero gradient is worth along
    that feasible motion. Also how many offsets are at a bound with the gradient pushing out."""
    lo, hi = track.bounds(vehicle.width_m)
    across = np.ones(track.n) if track.banking_rad is None else np.cos(track.banking_rad)
    room = hi - lo
    share = np.where(room > 0.0, (offsets - lo) / np.where(room > 0.0, room, 1.0), 0.5)
    at_lo = (offsets <= lo + AT_BOUND_M) & (grad > 0.0)
    at_hi = (offsets >= hi - AT_BOUND_M) & (grad < 0.0) & ~at_lo
    return grad * across * (0.5 - np.clip(share, 0.0, 1.0)), int(at_lo.sum() + at_hi.sum())


def sensitivity(track: Track, vehicle: Vehicle, *, result: OptimizeResult | None = None,
                mode: str = "flying", model: str = "point-mass", eps: float = SMOOTHING,
                iterations: int = POLISH_ITERATIONS,
                callback: ProgressCallback | None = None) -> Sensitivity:
    """The derivatives of the optimal lap time by each of the vehicle's figures (`KEYS`), at
    the optimal line: mintime's (`optimize(track, vehicle, mode=mode)`) or `result`, an
    optimization of this vehicle's lap time (objective "time", the point mass, this mode) on
    this track (its own track is used: the one with any pins' vertices in place; pins and a
    corridor do not move with the width, so they are not counted as its bounds).

    The envelope theorem (see the module): the partials at the line held fixed and, for the
    width, the bounds' KKT multipliers (`width_shares`), all from one value-and-gradient of
    the passes' adjoint. The estimate's optimum lies where the passes' branches cross (its
    gradient by free offsets up to 40 s/m on club at mintime's line), where the multipliers
    are not unique: so by default the figures are taken at the optimum of the smoothed
    estimate (`eps`, mintime's last smoothed stage: its line at the end of that stage, kept
    in the result's info['smoothed'], or else `iterations` of mintime's L-BFGS from the line,
    about 50-150 ms), whose derivatives are unique; its lap time (about
    0.01 % slower) is not reported: `time_s` is the line's own (the estimate). On club/gt the
    width's figure then agrees with central differences of re-optimized mintime lines to
    0.1 % (mintime's line itself: the multipliers +35 %), the others to 2 %. eps = 0: the
    estimate's own derivatives at the line as given (mu's, for eps > 0, holds the soft
    minima's widths fixed: they scale with mu).
    model: "point-mass", or "car": mintime's line for the car's own envelope, the figures
    (`car_keys`: the thesis's and the `[dynamics]` keys its envelope reads) by central
    differences of the car model's time at that smoothed stage's line held fixed, the width's
    by `width_shares` (see the module; some 10 s). `status` and `message` are the
    optimization's (the figures hold at an optimum: a line that stopped early is said so).
    callback: `optimize`'s progress events, then (car model) one per figure differenced."""
    _check_model(model)
    if not (np.isfinite(eps) and eps >= 0.0) or iterations < 0:
        raise InputError(f"sensitivity: eps must be >= 0 and iterations >= 0, got {eps}, "
                         f"{iterations}")
    if result is None:
        result = optimize(track, vehicle, mode=mode, model=model, callback=callback)
    else:
        if result.objective != "time" or result.lap.model != model:
            raise InputError(f"sensitivity: the result optimizes {result.objective} under the "
                             f"{result.lap.model} model; the envelope theorem needs the "
                             f"{model} model's time-optimal line")
        if result.vehicle != vehicle or (model == "car" and dynamics_for(result.vehicle)
                                         != dynamics_for(vehicle)):
            raise InputError(f"sensitivity: the result is for vehicle '{result.vehicle.name}', "
                             f"not '{vehicle.name}' (or not the same figures)")
        if result.lap.mode != mode:
            raise InputError(f"sensitivity: the result is a {result.lap.mode} lap, not {mode}")
        if result.track.n != track.n or result.track.name != track.name:
            raise InputError(f"sensitivity: the result is on track '{result.track.name}' "
                             f"({result.track.n} points), not '{track.name}' ({track.n})")
    track = result.track
    offsets = np.asarray(result.offsets, dtype=np.float64)
    at = offsets
    smoothed = result.info.get("smoothed") if isinstance(result.info, dict) else None
    if eps > 0.0 and smoothed is not None and smoothed[0] == eps:
        at = np.asarray(smoothed[1], dtype=np.float64)  # mintime's own stage: no polish
    elif eps > 0.0 and iterations > 0:
        problem = LineProblem(track, vehicle, mode=mode, model=model)
        at, _ = TimeMinimizer(problem, POLISH_MEMORY, PRECONDITION)(offsets, eps, iterations)
    _t, grad, shares = _evaluate(track, vehicle, at, mode, eps, model, callback)
    shares["width_m"], active = width_shares(track, vehicle, at, grad)
    message = result.message or ("optimal line" if result.success else "")
    if not result.success:
        message = f"the optimization did not converge ({message}): figures of its line"
    return _result(track, vehicle, offsets, mode, "optimal", result.time_s, shares, active,
                   result.status, message, model)


__all__ = ["CAR_KEYS", "DYNAMICS_STEPS", "KEYS", "STEPS", "UNITS", "ZERO_OFF", "Sensitivity",
           "car_keys", "figure", "line_sensitivity", "sensitivity", "step_label", "vary",
           "width_shares"]
