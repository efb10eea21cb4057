"""The simulator's vehicle data: the `[dynamics]` table of a vehicle TOML (all keys optional).

The optimizer's point mass needs only the figures of `Vehicle`; driving a car needs more: its
geometry, inertia, tyres, engine, gearbox and brakes. Each benchmark preset has its own defaults
(the `[dynamics]` table of its TOML in `racingline/cars/`); any other car starts from the gt
table with its yaw inertia and brake force scaled to its mass. A user's table overrides single
keys. Where the default figures come from:

- formula (a 2016 Formula 1 car): wheelbase 3.6 m, weight 45.5 % on the front axle and a
  15000 rpm limit with constant power above 10500 rpm (the fuel-flow limit) from the FIA 2016
  Formula One Technical and Sporting Regulations (art. 4.2, 5.1, 5.4); eight forward gears
  (art. 9.5); centre-of-gravity height 0.30 m and yaw inertia 1000 kg m^2, of the order
  Milliken & Milliken, *Race Car Vehicle Dynamics* (1995), ch. 18 gives;
- gt (a GT3 car): wheelbase 2.65 m, 6 gears, 9000 rpm, CG 0.45 m, 46 % front, yaw inertia
  1900 kg m^2 (Milliken & Milliken ch. 18, figures of the order of an Audi R8 LMS);
- road (a mid-size front-engined saloon): wheelbase 2.75 m, 6 gears, 6500 rpm, CG 0.55 m,
  58 % front, front-wheel drive, yaw inertia 2600 kg m^2 (Milliken & Milliken, table 5.2 and
  ch. 18; Gillespie, *Fundamentals of Vehicle Dynamics* (1992), ch. 6).
- av21 (the Dallara AV21 of the Indy Autonomous Challenge): TUM's params_dallaraAV21.yml
  (online_3D_racing_line_planning, LGPL-3.0), each figure traced in cars/av21.toml; a CVT
  (that model's constant power), the same tyre on both axles, the gt car's yaw inertia scaled
  to the mass and its steering rate where the file has none.
- Brake balance (60 / 70 / 78 % front): a little ahead of the ideal split at each car's
  braking limit, m g L_r / L + m a h / L on the front (0.59 / 0.70 / 0.78), so the front
  axle, not the rear, reaches its limit first.
- Steering: the input's reach falls with speed as in Unreal Engine 4's vehicle template, the
  thesis's simulator (SteeringCurve 0, 40, 120 km/h -> 1.0, 0.7, 0.6).
- Tyres: Pacejka's Magic Formula F_y = D sin(C atan(B a - E (B a - atan(B a)))) with D =
  mu F_z, so the peak friction is the vehicle's mu (Pacejka, *Tire and Vehicle Dynamics*,
  3rd ed. 2012, ch. 4: C about 1.3-1.5 for lateral force, B such that the force peaks at a
  slip angle of a few degrees); front B 22 / 20 / 14 per rad (peak at 7 / 8 / 10 degrees:
  race tyres peak earlier than road tyres). The rear axle is twice as stiff as the
  front (wider rear tyres and the roll-stiffness split, lumped into the single-track axle):
  with D = mu F_z and equal stiffness a car is neutral at rest and oversteers as soon as
  braking moves load forward (Milliken & Milliken ch. 5). With cornering stiffness ~ F_z^0.6,
  the gt car stays stable in a straight line under full braking (load 2.3 : 1 front to rear)
  only above about 1.95 times; the peak forces, and so the limit, do not change with it.
  The cornering stiffness B C D grows less than the load (Pacejka ch. 4: roughly as F_z^0.6
  near the nominal load): B = B_0 (F_z,0 / F_z)^q with F_z,0 the axle's static load and
  q = `tyre_load_sensitivity` (0.4), while the peak D = mu F_z stays linear, as the point mass
  has it.

The engine's `torque_shape` is the torque curve relative to its peak; it is scaled so that the
largest power over the rev range equals the vehicle's `power_kw`, so the simulator and the
lap-time estimate agree on the power.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, fields, replace
from importlib import resources

from .errors import InputError

#: the built-in cars, each with its [dynamics] table in racingline/cars/
PRESET_NAMES = ("formula", "gt", "road", "av21")  # av21: TUM's Dallara AV21 (issue 18)
DRIVES = ("rear", "front", "all")
DIFFERENTIALS = ("locked", "open", "limited-slip")
CORNERING_DRAGS = ("none", "slip-angle")
TRANSMISSIONS = ("automatic", "cvt")


@dataclass(frozen=True)
class Dynamics:
    """Chassis, tyre, engine, gearbox and brake data of a car (SI units, unit in the name)."""

    wheelbase_m: float = 2.65
    cg_height_m: float = 0.45
    front_weight_fraction: float = 0.46
    aero_front_fraction: float = 0.46  # share of the downforce on the front axle
    yaw_inertia_kgm2: float = 1900.0
    tyre_b: float = 20.0  # Magic Formula stiffness factor of the front tyres, 1/rad
    tyre_b_rear: float = 40.0  # and of the rear tyres
    tyre_load_sensitivity: float = 0.4  # q: cornering stiffness ~ F_z^(1 - q)
    tyre_c: float = 1.4  # shape factor
    tyre_e: float = 0.0  # curvature factor
    steer_max_rad: float = 0.35
    steer_rate_radps: float = 2.0  # how fast the steering can turn
    #: the steering input's reach against speed (the fraction of steer_max_rad at each speed),
    #: by default the curve of Unreal Engine 4's vehicle template, the thesis's simulator
    #: (SteeringCurve keys 0, 40, 120 km/h -> 1.0, 0.7, 0.6)
    steer_speed_kmh: tuple[float, ...] = (0.0, 40.0, 120.0)
    steer_speed_factor: tuple[float, ...] = (1.0, 0.7, 0.6)
    drive: str = "rear"
    transmission: str = "automatic"
    gear_ratios: tuple[float, ...] = (3.0, 2.2, 1.7, 1.38, 1.15, 0.98)
    final_drive: float = 3.7
    wheel_radius_m: float = 0.34
    engine_rpm: tuple[float, ...] = (1000.0, 3000.0, 5000.0, 7000.0, 9000.0)
    torque_shape: tuple[float, ...] = (0.6, 0.85, 1.0, 0.98, 0.8)
    shift_up_rpm: float = 8600.0
    shift_down_rpm: float = 5000.0
    shift_time_s: float = 0.05  # no drive while a gear changes
    #: m/s, 0: off. Also down a gear once the lower one, this much faster, would be under
    #: shift_up_rpm (a gearbox that readies the exit's gear: racingline's TORCS robot's rule,
    #: whose down-shift speeds one shift_down_rpm cannot hold)
    shift_down_margin_mps: float = 0.0
    brake_force_n: float = 30000.0  # all four brakes at full pedal
    brake_front_fraction: float = 0.6
    #: lateral load transfer (the car model's envelope): the distance between the left and
    #: right wheels, and the front axle's share of the roll stiffness (of the transfer)
    track_width_m: float = 1.6
    roll_stiffness_front_fraction: float = 0.5
    #: the height at which the tyres' side forces act on the body (the roll centre): the
    #: lateral transfer is m a_y (cg_height_m - roll_centre_height_m) / track_width_m
    roll_centre_height_m: float = 0.0
    #: the car model's own grip and downforce where they differ from the point mass's `mu`
    #: and `downforce_coefficient` (a fit that folds the tyres' load sensitivity into them,
    #: as `torcs car` makes); 0: the vehicle's
    tyre_mu: float = 0.0
    aero_downforce_coefficient: float = 0.0
    #: the tyres' friction against their load (TORCS's simuv2 law, wheel.cpp): a wheel's peak
    #: friction is mu (f_min + (f_max - f_min) exp(K F_z / F_op)), K = ln((1 - f_min) /
    #: (f_max - f_min)), so 1 at the operating load F_op; f_min = f_max = 1 (the default) is
    #: no load sensitivity (D = mu F_z, as the point mass); F_op = 0: 1.2 x the static load
    tyre_load_factor_min: float = 1.0
    tyre_load_factor_max: float = 1.0
    tyre_operating_load_n: float = 0.0
    #: how a driven axle shares its drive between its two wheels (the car model's envelope):
    #: "locked" (a spool, the default: the axle puts down its whole friction ellipse, the two
    #: wheels' together), "open" (equal drive on both wheels, so the axle gives at most twice
    #: what the lighter-loaded wheel has left beside its cornering force), "limited-slip"
    #: (the more-loaded wheel takes at most differential_bias_ratio times the other's drive)
    differential: str = "locked"
    #: the limited-slip differential's torque bias ratio (>= 1, dimensionless): the largest
    #: ratio of the two wheels' drive torques; 1 is an open differential, a large figure a
    #: locked one; read only with differential = "limited-slip"
    differential_bias_ratio: float = 2.0
    #: the tyres' drag while cornering (the car model's envelope): "slip-angle" (the
    #: default): each axle's side force F_y acts across its wheels, which run at the slip
    #: angle a the Magic Formula (tyre_b, tyre_b_rear, tyre_c, tyre_e, its load sensitivity)
    #: needs for it, so |F_y| sin a resists the motion (racingline.tyre): the drive must also
    #: give it and it helps the brakes, as in the simulator's car and TORCS's; "none" leaves
    #: it out (the envelope before it: 1-4 % optimistic for the benchmark cars' drives)
    cornering_drag: str = "slip-angle"

    def __post_init__(self) -> None:
        _validate(self, "dynamics")

    @property
    def max_rpm(self) -> float:
        return self.engine_rpm[-1]

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


_KEYS = {f.name: f for f in fields(Dynamics)}
_TUPLES = ("gear_ratios", "engine_rpm", "torque_shape", "steer_speed_kmh", "steer_speed_factor")
_STRINGS = {"drive": DRIVES, "transmission": TRANSMISSIONS, "differential": DIFFERENTIALS,
            "cornering_drag": CORNERING_DRAGS}
_FRACTIONS = ("front_weight_fraction", "aero_front_fraction", "brake_front_fraction",
              "roll_stiffness_front_fraction")


def _validate(d: Dynamics, source: str) -> None:
    for f in fields(d):
        v = getattr(d, f.name)
        if f.name in _STRINGS:
            if v not in _STRINGS[f.name]:
                raise InputError(f"{source}: field '{f.name}' must be one of "
                                 f"{', '.join(_STRINGS[f.name])}, got {v!r}")
        elif f.name == "steer_speed_kmh":
            if len(v) < 1 or not all(math.isfinite(x) and x >= 0 for x in v):
                raise InputError(f"{source}: field '{f.name}' needs finite numbers >= 0")
        elif f.name in _TUPLES:
            if len(v) < 1 or not all(math.isfinite(x) and x > 0 for x in v):
                raise InputError(f"{source}: field '{f.name}' needs positive finite numbers")
        elif f.name == "tyre_e":
            if not (math.isfinite(v) and v < 1.0):
                raise InputError(f"{source}: field 'tyre_e' must be below 1, got {v}")
        elif f.name == "tyre_load_sensitivity":
            if not (0.0 <= v < 1.0):
                raise InputError(f"{source}: field 'tyre_load_sensitivity' must be in [0, 1), "
                                 f"got {v}")
        elif f.name == "differential_bias_ratio":
            if not (math.isfinite(v) and v >= 1.0):
                raise InputError(f"{source}: field 'differential_bias_ratio' must be a finite "
                                 f"number >= 1 (1: an open differential), got {v}")
        elif f.name in _FRACTIONS:
            if not (0.0 <= v <= 1.0):
                raise InputError(f"{source}: field '{f.name}' must be in [0, 1], got {v}")
        elif f.name in ("shift_time_s", "tyre_operating_load_n", "roll_centre_height_m",
                        "shift_down_margin_mps",
                        "tyre_mu", "aero_downforce_coefficient"):
            if not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"{source}: field '{f.name}' must be >= 0, got {v}")
        elif not (math.isfinite(v) and v > 0.0):
            raise InputError(f"{source}: field '{f.name}' must be a positive finite number, "
                             f"got {v}")
    if len(d.engine_rpm) != len(d.torque_shape) or len(d.engine_rpm) < 2:
        raise InputError(f"{source}: 'engine_rpm' and 'torque_shape' need the same length "
                         "(at least 2)")
    if len(d.steer_speed_kmh) != len(d.steer_speed_factor) or any(
            b <= a for a, b in zip(d.steer_speed_kmh, d.steer_speed_kmh[1:], strict=False)):
        raise InputError(f"{source}: 'steer_speed_kmh' must increase and match "
                         "'steer_speed_factor' in length")
    if any(b <= a for a, b in zip(d.engine_rpm, d.engine_rpm[1:], strict=False)):
        raise InputError(f"{source}: 'engine_rpm' must increase")
    if any(b >= a for a, b in zip(d.gear_ratios, d.gear_ratios[1:], strict=False)):
        raise InputError(f"{source}: 'gear_ratios' must decrease from first gear to top")
    if d.roll_centre_height_m > d.cg_height_m:
        raise InputError(f"{source}: 'roll_centre_height_m' ({d.roll_centre_height_m:g}) must "
                         f"not be above 'cg_height_m' ({d.cg_height_m:g})")
    lo, hi = d.tyre_load_factor_min, d.tyre_load_factor_max
    if not (lo == hi == 1.0 or lo < 1.0 < hi):
        raise InputError(f"{source}: 'tyre_load_factor_min' must be below 1 and "
                         f"'tyre_load_factor_max' above it (or both 1: no load sensitivity), "
                         f"got {lo} and {hi}")
    if not d.engine_rpm[0] < d.shift_down_rpm < d.shift_up_rpm <= d.max_rpm:
        raise InputError(f"{source}: needs engine_rpm[0] < shift_down_rpm < shift_up_rpm <= "
                         "the last engine_rpm")


def dynamics_from_dict(data: dict, source: str, base: Dynamics | None = None) -> Dynamics:
    """A Dynamics from a TOML table: every key optional, the others from `base` (default:
    the gt figures); unknown keys and wrong types are one-line errors naming `source`."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: [dynamics] must be a table")
    values = {}
    for key, value in data.items():
        if key not in _KEYS:
            close = difflib.get_close_matches(key, list(_KEYS), n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"allowed: {', '.join(_KEYS)}"
            raise InputError(f"{source}: unknown key '{key}' in [dynamics] ({hint})")
        if key in _STRINGS:
            if not isinstance(value, str):
                raise InputError(f"{source}: [dynamics] field '{key}' must be a string")
        elif key in _TUPLES:
            if not isinstance(value, list) or not all(
                    isinstance(x, int | float) and not isinstance(x, bool) for x in value):
                raise InputError(f"{source}: [dynamics] field '{key}' must be a list of numbers")
            value = tuple(float(x) for x in value)
        else:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"{source}: [dynamics] field '{key}' must be a number, "
                                 f"got {value!r}")
            value = float(value)
        values[key] = value
    try:
        out = replace(base if base is not None else Dynamics(), **values)
    except InputError as err:  # __post_init__'s check, which names no file: name it
        text = str(err)
        raise InputError(f"{source} [dynamics]" + text[len("dynamics"):]
                         if text.startswith("dynamics:") else text) from None
    return out


def preset_dynamics(name: str) -> Dynamics:
    """The `[dynamics]` table of a built-in car's TOML."""
    text = resources.files("racingline").joinpath("cars", f"{name}.toml").read_text()
    return dynamics_from_dict(tomllib.loads(text).get("dynamics", {}), f"preset '{name}'")


def dynamics_for(vehicle) -> Dynamics:
    """The car's own table, else its preset's (by name), else gt's scaled to its mass."""
    own = getattr(vehicle, "dynamics", None)
    if own is not None:
        return own
    if vehicle.name in PRESET_NAMES:
        return preset_dynamics(vehicle.name)
    base = preset_dynamics("gt")
    scale = vehicle.mass_kg / 1300.0
    return replace(base, yaw_inertia_kgm2=base.yaw_inertia_kgm2 * scale,
                   brake_force_n=base.brake_force_n * scale)
