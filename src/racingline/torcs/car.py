"""A racingline vehicle from a TORCS car: the point mass's eight figures from the car's XML (its
category's XML filling what the car leaves out), each explained, and their calibration by test
laps in TORCS.

From TORCS 1.3.7's simuv2 (aero.cpp, car.cpp, engine.cpp):

- mass: the car's `Car/mass` plus its initial fuel, which simuv2 adds to the mass (kg);
- mu and downforce: fitted by least squares to the sum of the four tyres' largest forces
  from 10 m/s to 90 % of the top speed (wheel.cpp): each tyre's mu falls with its load as
  mu (lf_min + (lf_max - lf_min) exp(lf_K F_z / F_op)), times the camber's (1 + 0.05 sin(-18
  camber)), with each axle's static load and its share of the downforce (each wing's
  4 x 1.23 A_w sin(angle) v^2 by the lever rule between the axles, the ground effect's front
  and rear Clift v^2 hm, hm = 2 exp(-3 (1.5 sum of ride heights)^4)). A point mass with the
  tyres' own mu and the full downforce would overrate the grip at speed (car1-ow1: 12 % at
  75 m/s); the track's surface friction multiplies mu (`mu_scale` of the exported track);
- power: the largest torque x angular speed of the engine's curve up to the rev limiter, times
  the gearbox's and differential's efficiencies;
- drag: simuv2's body drag 0.645 Cx A v^2 plus each wing's 1.23 A_w sin(angle) v^2, written as
  rho S c_d / 2 with S the front area.

The vehicle's `[dynamics]` (the simulator's and the car model's data, `racingline.dynamics`)
comes from the same XML with simuv2's formulas (car.cpp, axle.cpp, susp.cpp, wheel.cpp,
brake.cpp, engine.cpp, transmission.cpp, steer.cpp), each key with its note
(`TorcsCar.dynamics_notes`, the comments of `vehicle_file`). These read the numbers as TORCS
does: in SI by tgf's units, the car's XML merged over its category's (the car's value within
the narrower range). The car model's own grip and downforce (`tyre_mu`: the tyres' mu with
the camber and the semi-pro robot's slip bonus at the peak; `aero_downforce_coefficient`: the
physical downforce) are the tyres' and wings' figures, where the point mass's `mu` and
`downforce_coefficient` are the fit above: the envelope applies simuv2's load factor once.
What a single-track car with one figure per key cannot hold is said in the notes: each axle's
roll centre (one lever for the lateral transfer, the axles' cornering shares weighted),
per-wheel tyres with combined slip and camber, one operating load for both axles,
gear-dependent down-shifts.

`race_setup` is racingline's car setup for a race: the suspension springs stiffer.

The model is a point mass; TORCS's car has load transfer, tyre slip and a driver that needs a
margin. **Calibration** runs test laps with racingline's robot on the car's own line and keeps
the largest grip (a factor on mu and downforce) whose laps stay clean (no damage, the car
inside the edges, all laps completed): the effective mu of the car as TORCS simulates it with
this driver.
"""

from __future__ import annotations

import json
import math
import re
import textwrap
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..dynamics import Dynamics
from ..errors import InputError
from ..vehicle import RHO, G, Vehicle

TORCS_RHO = 1.23  # simuv2's air density in the wing forces, kg/m^3


def _xml_root(path: Path) -> ET.Element:
    """A TORCS params XML's root element (its DOCTYPE, naming a local DTD, left out)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise InputError(f"{path}: cannot read ({err})") from None
    try:
        return ET.fromstring(re.sub(r"<!DOCTYPE[^>]*>", "", text))
    except ET.ParseError as err:
        raise InputError(f"{path}: not a TORCS params file ({err})") from None


def _read_params(path: Path) -> dict[str, dict[str, str]]:
    """A TORCS params XML as {section path: {attribute: value}}."""
    root = _xml_root(path)
    out: dict[str, dict[str, str]] = {}

    def walk(node: ET.Element, prefix: str) -> None:
        for sec in node.findall("section"):
            name = f"{prefix}/{sec.get('name')}" if prefix else sec.get("name", "")
            out[name] = {a.get("name"): a.get("val") for a in sec
                         if a.tag in ("attnum", "attstr")}
            walk(sec, name)

    walk(root, "")
    return out


# tgf's units (params.cpp, evalUnit): each name's factor to SI; a name not listed is 1 (N, l)
_UNIT_SI = {
    "feet": 0.304801, "ft": 0.304801, "deg": math.pi / 180.0, "h": 3600.0, "hour": 3600.0,
    "hours": 3600.0, "day": 86400.0, "days": 86400.0, "km": 1000.0, "mm": 0.001, "cm": 0.01,
    "in": 0.0254, "inch": 0.0254, "inches": 0.0254, "lbs": 0.45359237, "lb": 0.45359237,
    "lbf": 0.45359237 * G, "slug": 14.59484546, "slugs": 14.59484546, "kPa": 1000.0,
    "MPa": 1e6, "PSI": 6894.76, "psi": 6894.76, "rpm": math.pi / 30.0, "RPM": math.pi / 30.0,
    "percent": 0.01, "%": 0.01, "mph": 0.44704, "MPH": 0.44704,
}
RPM = math.pi / 30.0  # rad/s per rpm


def _unit_factor(unit: str | None) -> float:
    """The factor GfParmUnit2SI turns a value in `unit` into SI with: names joined by '.'
    multiply, all after a '/' divide, a '2' squares the name before it. As in TORCS, 'lbs'
    is a mass: a spring in lbs/in comes out in kg/m, read as N/m (1/9.81 of lbf/in)."""
    factor, name, divide = 1.0, "", False
    for ch in (unit or "") + ".":
        if ch in "./2":
            for _ in range(2 if ch == "2" else 1):
                f = _UNIT_SI.get(name, 1.0)
                factor = factor / f if divide else factor * f
            name = ""
            divide = divide or ch == "/"
        else:
            name += ch
    return factor


_NUMBER = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _leading_number(text: str | None) -> float | None:
    """The number `text` starts with, as tgf's sscanf("%g") reads it ("350.0.0" is 350), or
    None."""
    m = _NUMBER.match(text or "")
    return float(m.group(0)) if m else None


def _read_numbers(path: Path) -> dict[str, dict[str, tuple[float, float, float]]]:
    """A TORCS params XML's numbers as {section path: {name: (value, min, max)}} in SI, as
    tgf reads them: a missing min or max is the value, a range is widened to the value."""
    root = _xml_root(path)
    out: dict[str, dict[str, tuple[float, float, float]]] = {}

    def walk(node: ET.Element, prefix: str) -> None:
        for sec in node.findall("section"):
            name = f"{prefix}/{sec.get('name')}" if prefix else sec.get("name", "")
            table = out.setdefault(name, {})
            for att in sec.findall("attnum"):
                val = _leading_number(att.get("val"))
                if val is None:
                    raise InputError(f"{path}: '{name}/{att.get('name')}' is not a number "
                                     f"(val={att.get('val')!r})")
                lo = _leading_number(att.get("min"))
                hi = _leading_number(att.get("max"))
                lo, hi = (val if lo is None else lo), (val if hi is None else hi)
                f = _unit_factor(att.get("unit"))
                table[att.get("name")] = (val * f, min(lo, val) * f, max(hi, val) * f)
            walk(sec, name)

    walk(root, "")
    return out


def _merge_numbers(car: dict, cat: dict) -> dict[str, dict[str, tuple[float, float, float]]]:
    """The car's numbers merged over its category's as TORCS's GfParmMergeHandles does
    (raceinit.cpp): the car's value within the narrower of the two ranges (clamped to the
    larger minimum, then to the smaller maximum), a number either file lacks from the other."""
    out = {sec: dict(vals) for sec, vals in cat.items()}
    for sec, vals in car.items():
        table = out.setdefault(sec, {})
        for key, (val, lo, hi) in vals.items():
            if key in table:
                _, clo, chi = table[key]
                lo, hi = max(lo, clo), min(hi, chi)
                val = min(max(val, lo), hi)
            table[key] = (val, lo, hi)
    return out


@dataclass(frozen=True)
class TorcsCar:
    """A TORCS car's figures (SI) and the racingline vehicle made of them."""

    name: str
    vehicle: Vehicle
    notes: tuple[str, ...]
    gear_ratios: tuple[float, ...]
    wheelbase_m: float
    #: the simulator's and the car model's data (vehicle.dynamics), and the note on each key
    dynamics: Dynamics
    dynamics_notes: tuple[tuple[str, str], ...]


def _grip_fit(num, wheels: tuple[str, ...], mass_kg: float, weight0_n: float,
              front_share: float, down: tuple[float, float], area_m2: float, power_w: float,
              drag_n_per_v2: float) -> tuple[float, float, str]:
    """The point mass's (mu, c_df) fitted by least squares to the sum of the four tyres'
    largest forces (simuv2's wheel.cpp: load sensitivity and camber) from 10 m/s to 90 % of
    the top speed, with `down` (N per v^2 on the front and rear axle) on the static loads."""
    g = 9.81
    v_top = (power_w / max(drag_n_per_v2, 1e-6)) ** (1.0 / 3.0)
    v = np.linspace(10.0, 0.9 * v_top, 200)
    total = np.zeros_like(v)
    for i, w in enumerate(wheels):
        axle = 0 if i < 2 else 1
        share = front_share if axle == 0 else 1.0 - front_share
        w0 = weight0_n * share / 2.0  # simuv2's weight0: the car's mass without fuel
        f_op = num(w, "operating load", 1.2 * w0)
        lf_min = min(0.8, num(w, "load factor min", 0.8))
        lf_max = max(1.6, num(w, "load factor max", 1.6))
        lf_k = math.log((1.0 - lf_min) / (lf_max - lf_min))
        camber = 1.0 + 0.05 * math.sin(-math.radians(num(w, "camber", 0.0)) * 18.0)
        fz = mass_kg * g * share / 2.0 + down[axle] * v * v / 2.0
        mu = num(w, "mu", 1.0) * (lf_min + (lf_max - lf_min) * np.exp(lf_k * fz / f_op))
        total += mu * fz * camber
    a = np.column_stack([np.ones_like(v), v * v])
    (c0, c1), *_ = np.linalg.lstsq(a, total / mass_kg, rcond=None)
    mu_eq = c0 / g
    c_df = 2.0 * mass_kg * c1 / (mu_eq * RHO * area_m2)
    return float(mu_eq), float(c_df), f"{v[0]:.0f}-{v[-1]:.0f} m/s"


def car_names(datadir: Path) -> list[str]:
    return sorted(p.name for p in (datadir / "cars").iterdir()
                  if (p / f"{p.name}.xml").exists())


WINGS = ("Front Wing", "Rear Wing")


def wing_ranges(datadir: Path, name: str) -> tuple[tuple[float, float, float], ...]:
    """(min, car's value, max) of the front and rear wing's angle (deg) of TORCS car `name`:
    the setup's range (the car's value alone where the car has no range or no wing)."""
    root = _xml_root(_car_path(datadir, name))
    out = []
    for wing in WINGS:
        sec = next((s for s in root.iter("section") if s.get("name") == wing), None)
        att = None if sec is None else next(
            (a for a in sec.findall("attnum") if a.get("name") == "angle"), None)
        val = 0.0 if att is None else float(att.get("val"))
        lo = val if att is None or att.get("min") is None else float(att.get("min"))
        hi = val if att is None or att.get("max") is None else float(att.get("max"))
        out.append((lo, val, hi))
    return tuple(out)


def _car_path(datadir: Path, name: str) -> Path:
    path = datadir / "cars" / name / f"{name}.xml"
    if not path.exists():
        raise InputError(f"unknown TORCS car '{name}' (cars: {', '.join(car_names(datadir))})")
    return path


class _Figures:
    """A TORCS car's figures as simuv2 reads them: its numbers in SI, the car's XML merged
    over its category's (`_merge_numbers`), its strings the car's else the category's. A
    number neither file has is a one-line error naming the car's XML and the section/key,
    unless a default (simuv2's own) is given."""

    def __init__(self, path: Path, numbers: dict, car: dict, cat: dict) -> None:
        self.path = path
        self._numbers = numbers
        self._strings = (car, cat)

    def num(self, section: str, key: str, default: float | None = None) -> float:
        got = self._numbers.get(section, {}).get(key)
        if got is not None:
            return got[0]
        if default is None:
            raise InputError(f"{self.path}: no '{section}/{key}'")
        return default

    def top(self, section: str, key: str) -> float:
        """The largest value the merged range allows (a setup's limit)."""
        got = self._numbers.get(section, {}).get(key)
        if got is None:
            raise InputError(f"{self.path}: no '{section}/{key}'")
        return got[2]

    def text(self, section: str, key: str, default: str) -> str:
        for src in self._strings:
            val = src.get(section, {}).get(key)
            if val not in (None, ""):
                return val.strip()
        return default

    def sections(self, prefix: str) -> list[str]:
        """The sections just below `prefix` (e.g. the torque curve's points)."""
        return [s for s in self._numbers if s.startswith(prefix) and "/" not in
                s[len(prefix):]]


WHEELS = ("Front Right Wheel", "Front Left Wheel", "Rear Right Wheel", "Rear Left Wheel")
_DRIVES = {"RWD": ("rear", "Rear Differential", (2, 3)),
           "FWD": ("front", "Front Differential", (0, 1)),
           "4WD": ("all", "Central Differential", (0, 1, 2, 3))}
#: racingline's robot (robot/racingline.cpp, shift()): up at this share of the rev limiter,
#: down when the lower gear would be below it with this margin (m/s)
ROBOT_SHIFT, ROBOT_SHIFT_MARGIN_MPS = 0.95, 4.0


def _mean(xs) -> float:
    xs = list(xs)
    return sum(xs) / len(xs)


SKID_FACTOR = 0.3  # simuv2's simSkidFactor for a semi-pro driver (categories.cpp)


def _peak_slip(b: float, c: float, e: float) -> float:
    """The slip s at which simuv2's magic formula sin(C atan(B s (1 - E) + E atan(B s)))
    peaks: C atan(x) = pi / 2 with x = B s (1 - E) + E atan(B s), solved for B s by
    bisection (x grows with it); 1.5 (simuv2's cap on s) where it never peaks (C <= 1)."""
    if c <= 1.0:
        return 1.5
    target = math.tan(math.pi / (2.0 * c))
    lo, hi = 0.0, 1e6
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid * (1.0 - e) + e * math.atan(mid) < target:
            lo = mid
        else:
            hi = mid
    return min(0.5 * (lo + hi) / b, 1.5)


#: simuv2's differential types (differential.cpp) as the car model's `differential`
_DIFFERENTIALS = {"SPOOL": "locked", "FREE": "open", "LIMITED SLIP": "open",
                  "VISCOUS COUPLER": "limited-slip"}


def _differential(figures: _Figures, kind: str, first_gear_nm: float,
                  notes: dict[str, str]) -> tuple[str, float]:
    """The car model's (differential, differential_bias_ratio) of the driven axles'
    differentials (differential.cpp), their notes in `notes`; `first_gear_nm` is the
    engine's peak torque through first gear and the final drive (at the wheels)."""
    axles = {"RWD": ("Rear Differential",), "FWD": ("Front Differential",),
             "4WD": ("Front Differential", "Rear Differential")}[kind]
    found = []
    for sec in axles:
        typ = figures.text(sec, "type", "NONE")
        if typ not in _DIFFERENTIALS:
            raise InputError(f"{figures.path}: '{sec}/type' must be one of "
                             f"{', '.join(_DIFFERENTIALS)}, got {typ!r} (simuv2 drives no "
                             "wheel through a differential of type NONE)")
        found.append((sec, typ))
    # the most open of the driven axles' (4WD: the central one is taken as locked)
    rank = {"open": 0, "limited-slip": 1, "locked": 2}
    sec, typ = min(found, key=lambda st: rank[_DIFFERENTIALS[st[1]]])
    out = _DIFFERENTIALS[typ]
    why = {
        "SPOOL": "a SPOOL turns both wheels at one speed (updateSpool): locked",
        "FREE": "FREE gives each wheel half the torque (with the spider gear's reaction): "
                "open",
    }
    if typ == "LIMITED SLIP":
        slip = figures.num(sec, "max slip bias", 0.03)
        lock = figures.num(sec, "locking input torque", 3000.0)
        why["LIMITED SLIP"] = (
            f"simuv2's LIMITED SLIP (max slip bias {slip:g}, locking input torque {lock:g} "
            "N m) splits the torque exactly as FREE (bias 0 in differential.cpp) while the "
            "wheels' spin differs by less than max slip bias x (1 - T / locking input "
            "torque) of their sum, T the torque into it, and is a SPOOL only above the "
            f"locking torque (the engine's peak through first gear is {first_gear_nm:.0f} "
            "N m; the traction control holds T to what the tyres put down): open. Measured: "
            "car1-trb1's races with its rear differential set to FREE were the same to the "
            "millisecond on g-track-1 and aalborg (grip 0.90), car1-ow1's within 0.04 s on "
            "g-track-1 (grip 0.95)")
    if typ == "VISCOUS COUPLER":
        lo = figures.num(sec, "min torque bias", 0.05)
        bias = (1.0 - lo) / lo if 0.0 < lo < 0.5 else 1.0
        why["VISCOUS COUPLER"] = (
            f"a VISCOUS COUPLER gives the faster wheel at least min torque bias {lo:g} of the "
            "torque: limited-slip with the ratio (1 - it) / it")
    else:
        bias = 1.0 if out == "open" else Dynamics().differential_bias_ratio
    notes["differential"] = f"{sec}/type {typ}: {why[typ]}"
    notes["differential_bias_ratio"] = (
        f"{bias:g}: " + ("(1 - min torque bias) / min torque bias" if out == "limited-slip"
                         else "not read with a locked differential" if out == "locked"
                         else "an open differential's (equal torques)"))
    return out, bias


def _torcs_dynamics(figures: _Figures, down: tuple[float, float]
                    ) -> tuple[Dynamics, tuple[tuple[str, str], ...]]:
    """The `[dynamics]` table of a TORCS car from its `figures` with simuv2 1.3.7's formulas,
    with `down` (N per v^2 on the front and rear axle), and the note on each key: where it
    comes from in the XML and in simuv2."""
    path, si, text = figures.path, figures.num, figures.text
    notes: dict[str, str] = {}
    susp = tuple(w.replace("Wheel", "Suspension") for w in WHEELS)
    brakes = tuple(w.replace("Wheel", "Brake") for w in WHEELS)
    # -- chassis (car.cpp SimCarConfig, axle.cpp)
    xf, xr = si("Front Axle", "xpos"), si("Rear Axle", "xpos")
    if xf <= xr:
        raise InputError(f"{path}: 'Front Axle/xpos' ({xf:g} m) must be ahead of "
                         f"'Rear Axle/xpos' ({xr:g} m)")
    wheelbase = xf - xr
    notes["wheelbase_m"] = (f"Front Axle/xpos {xf:g} - Rear Axle/xpos {xr:g} m (simuv2 puts "
                            "each wheel at its axle's xpos)")
    front = si("Car", "front-rear weight repartition", 0.5)
    notes["front_weight_fraction"] = (
        f"Car/front-rear weight repartition {front:g}: simuv2 puts the centre of gravity at "
        f"that share of the wheelbase from the rear axle (statGC.x = {front:g} x_front + "
        f"{1 - front:g} x_rear) and the fuel at it, so the static split is the repartition")
    gc = si("Car", "GC height")
    ride = [si(w, "ride height") for w in WHEELS]
    ride_f, ride_r = _mean(ride[:2]), _mean(ride[2:])
    ride_cg = ride_r + (ride_f - ride_r) * front
    rc_f = si("Front Axle", "roll center height", 0.15)
    rc_r = si("Rear Axle", "roll center height", 0.15)
    notes["cg_height_m"] = (
        f"Car/GC height {gc:g} m + the static ride height under the centre of gravity "
        f"{ride_cg * 1000:.1f} mm (front {ride_f * 1000:g}, rear {ride_r * 1000:g} mm, weighted "
        "by the repartition): simuv2's GC height is above the body's floor, which sits at "
        "the ride height over the road (wheel pos.z = GC z - GC height), and its pitch moment "
        "takes each tyre's F_x at GC height + ride height (car.cpp). Its roll moment takes a "
        "tyre's F_y at its axle's roll center height instead (F_y x rollCenter: front "
        f"{rc_f:g}, rear {rc_r:g} m), so its lateral load transfer is that of a centre of "
        f"gravity {rc_f * front + rc_r * (1 - front):.4f} m high (the axles' cornering shares "
        "weighted): roll_centre_height_m holds that")
    # simuv2's roll moment is sum F_y x rollCenter: the axles' cornering shares (front m a_y
    # x the repartition) weight their roll centre heights into the transfer's lever
    h_lat = rc_f * front + rc_r * (1.0 - front)
    h_rc = min(max(gc + ride_cg - h_lat, 0.0), gc + ride_cg)
    clipped = ("" if h_rc == gc + ride_cg - h_lat else
               f"; clipped to [0, cg_height_m]: the lever {h_lat:g} m is beyond what one "
               "height below the centre of gravity holds")
    notes["roll_centre_height_m"] = (
        f"cg_height_m - {h_lat:.4f} m, so that the lateral load transfer m a_y (cg_height_m - "
        "roll_centre_height_m) / track_width_m is simuv2's: its roll moment takes each tyre's "
        "F_y at its axle's roll center height (car.cpp, F_y x rollCenter; axle.cpp, default "
        f"0.15 m), Front Axle {rc_f:g} m and Rear Axle {rc_r:g} m weighted by the axles' "
        f"cornering shares ({front:g} front){clipped}")
    m_dry = si("Car", "mass")
    length, width = si("Car", "body length"), si("Car", "body width")
    k = si("Car", "mass repartition coefficient")
    izz = m_dry * (width ** 2 + (k * length) ** 2) / 12.0
    notes["yaw_inertia_kgm2"] = (
        f"simuv2's I_z = m (w^2 + (k l)^2) / 12 (car.cpp) with Car/mass {m_dry:g} kg (without "
        f"the fuel: simuv2 adds it to the mass, not to the inertia), body width w {width:g} m, "
        f"body length l {length:g} m and the mass repartition coefficient k {k:g}")
    y = [si(w, "ypos") for w in WHEELS]
    track_f, track_r = y[1] - y[0], y[3] - y[2]
    if track_f <= 0 or track_r <= 0:
        raise InputError(f"{path}: the left wheels' 'ypos' must be above the right wheels' "
                         f"(front {y[1]:g} / {y[0]:g}, rear {y[3]:g} / {y[2]:g} m)")
    track = (track_f + track_r) / 2.0
    notes["track_width_m"] = (f"the mean of the front track {track_f:g} m and the rear "
                              f"{track_r:g} m (left minus right wheel's ypos)")

    def roll_stiffness(factor: float) -> tuple[float, float]:
        """Each axle's roll stiffness (N m/rad) with the springs `factor` times stiffer
        (within their range)."""
        out = []
        for axle, t in ((0, track_f), (1, track_r)):
            ks = [min(si(susp[i], "spring") * factor, figures.top(susp[i], "spring"))
                  for i in (2 * axle, 2 * axle + 1)]
            bc = [si(susp[i], "bellcrank", 1.0) for i in (2 * axle, 2 * axle + 1)]
            bar = si(("Front Anti-Roll Bar", "Rear Anti-Roll Bar")[axle], "spring", 0.0)
            out.append(t * t / 4.0 * (ks[0] * bc[0] ** 2 + ks[1] * bc[1] ** 2)
                       + bar * t * t * (bc[0] + bc[1]) / 2.0)
        if out[0] + out[1] <= 0.0:
            raise InputError(f"{path}: no roll stiffness (the suspensions' and anti-roll "
                             "bars' 'spring' are all 0)")
        return out[0], out[1]

    kf, kr = roll_stiffness(1.0)
    roll_front = kf / (kf + kr)
    kf2, kr2 = roll_stiffness(SPRING_FACTOR)
    setup = ("the same" if abs(kf2 / (kf2 + kr2) - roll_front) < 5e-4
             else f"{kf2 / (kf2 + kr2):.3f}")
    notes["roll_stiffness_front_fraction"] = (
        f"the front axle's share of the roll stiffness, {kf:.0f} of {kf + kr:.0f} N m/rad: per "
        "axle t^2 / 4 (k_R b_R^2 + k_L b_L^2) + k_bar t^2 (b_R + b_L) / 2 with the "
        "suspensions' spring k (simuv2 scales the wheel's travel and the spring's force by the "
        "bellcrank b, susp.cpp) and the anti-roll bar's k_bar on the bellcrank-scaled travel "
        "(axle.cpp); TORCS reads lbs/in as kg/m (tgf), which the share does not see; the "
        "axle's third spring acts in heave only; in racingline's race setup (springs x"
        f"{SPRING_FACTOR:g} within their range) {setup}")
    total_down = down[0] + down[1]
    aero_front = down[0] / total_down if total_down > 0 else front
    notes["aero_front_fraction"] = (
        f"the front axle's share of the downforce at the static ride heights, {down[0]:.4f} "
        f"of {total_down:.4f} v^2 N (the front ground effect and each wing's share by the "
        "lever rule between the axles, as for downforce_coefficient, of which this is the "
        "physical figure before the fit's trade with mu); the ground effect grows "
        "as the ride height falls under load, which a fixed share does not follow"
        if total_down > 0 else "no downforce: the weight's share (it multiplies nothing)")
    # -- tyres (wheel.cpp SimWheelConfig, SimWheelUpdateForce)
    weight0 = [m_dry * G * (front if i < 2 else 1 - front) / 2.0 for i in range(4)]
    ca = [si(w, "stiffness", 30.0) for w in WHEELS]
    cs = [2.0 - math.asin(min(1.0, max(0.1, si(w, "dynamic friction", 0.8)))) * 2.0 / math.pi
          for w in WHEELS]
    es = [min(1.0, si(w, "elasticity factor", 0.7)) for w in WHEELS]
    c = _mean(cs)
    b_f, b_r = _mean(ca[:2]) / c, _mean(ca[2:]) / c
    rf = [si(w, "dynamic friction", 0.8) for w in WHEELS]
    notes["tyre_c"] = (
        f"simuv2's C = 2 - asin(R) 2 / pi (wheel.cpp) with R = the wheels' dynamic friction "
        f"({', '.join(f'{r:g}' for r in rf)}; the force after the peak), mean of the four "
        f"({', '.join(f'{x:.4f}' for x in cs)})")
    notes["tyre_b"] = (
        f"simuv2's B = Ca / C with Ca = the front wheels' stiffness ({ca[0]:g}, {ca[1]:g}) "
        f"and C = tyre_c. simuv2's magic formula F = D sin(C atan(B s (1 - E) + E atan(B "
        "s))) is this one; its slip s is the wheel's combined slip, sqrt(s_x^2 + sin^2 a), "
        "so in pure cornering s = sin a, = a (rad) within 1 % to 14 degrees: B per rad of "
        "slip angle. For racingline's robot (no 'skill level' in its robot XML: semi-pro) "
        "simuv2 also multiplies F by 1 + 0.3 min(s, 1.5) (simSkidFactor), which no "
        "Magic Formula coefficient holds (tyre_mu takes it at the peak)")
    notes["tyre_b_rear"] = (f"B = Ca / C with the rear wheels' stiffness ({ca[2]:g}, "
                            f"{ca[3]:g}), as tyre_b")
    e = min(_mean(es), 0.999)
    notes["tyre_e"] = (
        f"the wheels' elasticity factor E ({', '.join(f'{x:g}' for x in es)}; simuv2's "
        "default 0.7, at most 1), mean of the four: simuv2's Bx (1 - E) + E atan(Bx) is "
        "Pacejka's Bx - E (Bx - atan(Bx))" + ("; 0.999 for 1 (racingline's needs E < 1)"
                                              if e != _mean(es) else ""))
    notes["tyre_load_sensitivity"] = (
        "0: simuv2's B and C do not change with the load; its tyres lose grip with load "
        "through the friction instead (tyre_load_factor_*)")
    lf_min = [min(0.8, si(w, "load factor min", 0.8)) for w in WHEELS]
    lf_max = [max(1.6, si(w, "load factor max", 1.6)) for w in WHEELS]
    grip = [si(w, "mu", 1.0) * (1.0 + 0.05 * math.sin(-si(w, "camber", 0.0) * 18.0))
            for w in WHEELS]
    notes["tyre_load_factor_min"] = (
        "simuv2's lfMin, min(0.8, the wheels' 'load factor min') (wheel.cpp: the XML can only "
        f"lower it; {', '.join(f'{x:g}' for x in lf_min)}), mean of the four: mu (lfMin + "
        "(lfMax - lfMin) exp(lfK F_z / opLoad)), lfK = ln((1 - lfMin) / (lfMax - lfMin)); "
        "its mu is the wheel's own times its camber's 1 + 0.05 sin(-18 camber): front "
        f"{grip[0]:.4f}, rear {grip[2]:.4f}, where the point mass's mu is a fit over speed "
        "that already holds this load sensitivity")
    notes["tyre_load_factor_max"] = (
        f"simuv2's lfMax, max(1.6, the wheels' 'load factor max') "
        f"({', '.join(f'{x:g}' for x in lf_max)}), mean of the four")
    # the peak of simuv2's tyre: its magic formula peaks at sin(C atan(...)) = 1, and F is
    # also multiplied by 1 + SKID_FACTOR min(s, 1.5) (simSkidFactor of the robot's skill)
    peaks = [_peak_slip(bb, c, min(es[i], 0.999)) for i, bb in enumerate(
        ca[i] / cs[i] for i in range(4))]
    own = [grip[i] * (1.0 + SKID_FACTOR * peaks[i]) for i in range(4)]
    tyre_mu = _mean(own)
    notes["tyre_mu"] = (
        "the car model's own tyre friction (its load factor applied by the envelope, once): "
        "the wheels' mu x the camber's 1 + 0.05 sin(-18 camber) (front "
        f"{grip[0]:.4f}, rear {grip[2]:.4f}) x simuv2's skid bonus 1 + {SKID_FACTOR:g} s at "
        "the magic formula's peak slip s (front "
        f"{peaks[0]:.3f}, rear {peaks[2]:.3f}: {1 + SKID_FACTOR * peaks[0]:.4f}, "
        f"{1 + SKID_FACTOR * peaks[2]:.4f}), mean of the four. simuv2 multiplies F by 1 + "
        "simSkidFactor[skill] min(s, 1.5) (wheel.cpp, categories.cpp: 0.3 for racingline's "
        "robot, semi-pro, no 'skill level' in its XML); past the peak the product still rises "
        "slowly with s while the car slides off its line, so the peak's bonus is the force "
        "a driver holds; the point mass's mu is a fit over speed with the load factor folded "
        "in (`mu` above), which the car model must not apply twice")
    total_c = 2.0 * (down[0] + down[1]) / (RHO * si("Aerodynamics", "front area"))
    notes["aero_downforce_coefficient"] = (
        f"the physical downforce {down[0] + down[1]:.4f} v^2 N (the wings' 4 x 1.23 A_w "
        "sin(angle) v^2 and the ground effect's (front + rear Clift) hm v^2 at the static ride "
        "heights, as for aero_front_fraction) = rho S c_df / 2 with S the front area, where the "
        "point mass's downforce_coefficient is the fit's trade with its mu")
    ops = [si(w, "operating load", 1.2 * w0) for w, w0 in zip(WHEELS, weight0, strict=True)]
    notes["cornering_drag"] = (
        "slip-angle: simuv2 puts each tyre's side force across its wheel (wheel.cpp, the "
        "force along and across the wheel's plane, the slip s_y = sin a), so F_y sin a resists "
        "the car's motion while it corners, the Magic Formula's slope B C = the wheels' "
        "stiffness at small slip. Measured: car1-trb1 at full throttle on g-track-1 (grip 0.8 "
        "and 0.9, 2 races) accelerated 0.45 m/s^2 below the derived engine and drag on the "
        "straights and 1.4 m/s^2 below them at 16-30 m/s^2 of lateral acceleration, the "
        "driven wheels at s_y 0.05-0.06")
    notes["tyre_operating_load_n"] = (
        "simuv2's opLoad per wheel, the wheels' 'operating load' or 1.2 x the wheel's static "
        f"load without the fuel (weight0, car.cpp): front {ops[0]:.1f}, rear {ops[2]:.1f} N, "
        "mean of the four (one figure for both axles)")
    # -- engine (engine.cpp)
    # rpm as in the XML (tgf's rad/s back to rpm, rounded off the float's last digits)
    pts = sorted((round(si(s, "rpm") / RPM, 6), si(s, "Tq"))
                 for s in figures.sections("Engine/data points/"))
    if len(pts) < 2:
        raise InputError(f"{path}: no engine torque curve (Engine/data points)")
    limiter = round(si("Engine", "revs limiter", pts[-1][0] * RPM) / RPM, 6)
    tickover = round(si("Engine", "tickover", 150.0) / RPM, 6)
    lo, hi = max(tickover, pts[0][0]), min(limiter, pts[-1][0])
    if lo >= hi:
        raise InputError(f"{path}: 'Engine/tickover' ({tickover:.0f} rpm) must be below "
                         f"'Engine/revs limiter' ({limiter:.0f} rpm) and the torque curve's "
                         "last point")
    rpm = [lo] + [r for r, _ in pts if lo < r < hi] + [hi]
    torque = np.interp(rpm, [r for r, _ in pts], [t for _, t in pts])
    if not (torque > 0).all():
        raise InputError(f"{path}: the torque curve (Engine/data points) must be positive "
                         f"from the tickover ({lo:.0f} rpm) to the rev limiter ({hi:.0f} rpm)")
    shape = tuple(float(t) for t in torque / torque.max())
    notes["engine_rpm"] = (
        f"Engine/data points from the tickover {tickover:.0f} rpm to the rev limiter "
        f"{limiter:.0f} rpm (simuv2 interpolates the points linearly, runs no lower than the "
        "tickover and cuts the torque above the limiter; the turbo keys are not read)")
    notes["torque_shape"] = (
        f"the curve's torque at engine_rpm over its peak {torque.max():.1f} N m; racingline "
        "scales it to power_kw's peak power (the gears' and differential's efficiencies)")
    # -- drivetrain (transmission.cpp, differential.cpp)
    kind = text("Drivetrain", "type", "RWD")
    if kind not in _DRIVES:
        raise InputError(f"{path}: 'Drivetrain/type' must be RWD, FWD or 4WD, got {kind!r}")
    drive, diff, driven = _DRIVES[kind]
    notes["drive"] = f"Drivetrain/type {kind}"
    notes["transmission"] = (
        "automatic: simuv2's gearbox is manual (the robot asks for a gear), racingline's robot "
        "shifts by rpm (shift_up_rpm, shift_down_rpm)")
    gears = []
    while si(f"Gearbox/gears/{len(gears) + 1}", "ratio", 0.0) > 0.0:
        gears.append(si(f"Gearbox/gears/{len(gears) + 1}", "ratio"))
    if not gears:
        raise InputError(f"{path}: no 'Gearbox/gears/1/ratio'")
    notes["gear_ratios"] = ("Gearbox/gears/1.../ratio, the gearbox alone (simuv2's overall "
                            "ratio is each times the differential's, final_drive)")
    final = si(diff, "ratio")
    notes["final_drive"] = f"{diff}/ratio (the driven differential of {kind})"
    differential, bias = _differential(figures, kind, torque.max() * gears[0] * final, notes)
    radius = [si(w, "rim diameter") / 2.0 + si(w, "tire width") * si(w, "tire height-width "
                                                                          "ratio")
              for w in WHEELS]
    wheel_r = _mean(radius[i] for i in driven)
    notes["wheel_radius_m"] = (
        "the driven wheels' radius, rim diameter / 2 + tire width x tire height-width ratio "
        f"(wheel.cpp): front {radius[0]:.4f}, rear {radius[2]:.4f} m")
    notes["shift_time_s"] = ("Gearbox/shift time: simuv2's clutch takes that long to engage "
                             "again after a shift")
    # shift points: racingline's robot's (TORCS leaves them to the robot)
    up = ROBOT_SHIFT * hi
    to_rpm = final / wheel_r / RPM  # engine rpm per m/s per unit of gear ratio
    downs = [up * gears[i] / gears[i - 1] - ROBOT_SHIFT_MARGIN_MPS * gears[i] * to_rpm
             for i in range(1, len(gears))]
    step_min = min((b / a for a, b in zip(gears, gears[1:], strict=False)), default=1.0)
    if downs:
        step = int(np.argmin(downs))
        down = downs[step]
        why = (f"the lower gear's rpm at 4 m/s more under shift_up_rpm: {down:.0f} rpm from "
               f"gear {step + 2} to {step + 1} (the largest step); the higher gears come "
               f"down earlier (up to {max(downs):.0f} rpm): shift_down_margin_mps holds "
               "that")
    else:
        down = (lo + up) / 2.0
        why = "one gear: half-way between the tickover and shift_up_rpm"
    if not lo < down:
        down = (lo + up * step_min) / 2.0
        why += (f"; that is below the tickover, so {down:.0f} rpm, half-way from it to "
                "where the largest step lands")
    gain = []  # where the next gear pulls harder than this one below shift_up_rpm
    for a, b in zip(gears, gears[1:], strict=False):
        r = np.linspace(lo, up, 400)
        here = np.interp(r, rpm, torque) * a
        nxt = np.where(r * b / a >= lo, np.interp(r * b / a, rpm, torque), 0.0) * b
        gain.append(float(r[np.argmax(nxt > here)]) if (nxt > here).any() else None)
    where = ("the next gear pulls harder than this one nowhere below it" if all(
        g is None for g in gain) else "the next gear pulls harder from " + ", ".join(
        f"{g:.0f} rpm in gear {i + 1}" for i, g in enumerate(gain) if g is not None))
    notes["shift_up_rpm"] = (
        f"racingline's robot's up-shift (TORCS leaves the shifts to the robot): "
        f"{ROBOT_SHIFT:g} x the rev limiter {hi:.0f} rpm; {where}")
    notes["shift_down_rpm"] = f"racingline's robot's down-shift, {why}"
    notes["shift_down_margin_mps"] = (
        f"racingline's robot's down-shift rule: down a gear once the lower one, "
        f"{ROBOT_SHIFT_MARGIN_MPS:g} m/s faster, would be under shift_up_rpm (each gear's own "
        "down-shift speed)")
    # -- brakes (brake.cpp)
    rep = si("Brake System", "front-rear brake repartition")
    pressure = si("Brake System", "max pressure")
    forces = []
    for i, b in enumerate(brakes):
        p = pressure * (rep if i < 2 else 1.0 - rep)
        tq = si(b, "disk diameter") / 2.0 * si(b, "piston area") * si(b, "mu") * p
        forces.append(tq / radius[i])
    brake_n = sum(forces)
    notes["brake_force_n"] = (
        "the four wheels' brake torque at full pedal over their radius: simuv2's torque is "
        "disk diameter / 2 x piston area x mu x the wheel's pressure, max pressure "
        f"{pressure / 1000:g} kPa x the repartition {rep:g} on the front wheels and 1 - it on "
        f"the rear: front {forces[0]:.0f}, rear {forces[2]:.0f} N a wheel")
    notes["brake_front_fraction"] = (
        f"the front wheels' share of that force, {forces[0] + forces[1]:.0f} of {brake_n:.0f} "
        f"N: Brake System/front-rear brake repartition {rep:g} splits the pressure, and the "
        "front and rear disks, pistons and wheels differ")
    # -- steering (steer.cpp)
    lock = si("Steer", "steer lock")
    notes["steer_max_rad"] = (f"Steer/steer lock {math.degrees(lock):g} deg (simuv2 steers "
                              "the inner wheel by it, the outer by Ackermann's angle)")
    rate = si("Steer", "max steer speed", 1.0)
    notes["steer_rate_radps"] = f"Steer/max steer speed {math.degrees(rate):g} deg/s"
    notes["steer_speed_kmh"] = ("simuv2 steers by the full lock at every speed: one key, "
                                "factor 1 (no speed curve)")
    notes["steer_speed_factor"] = "1 at every speed (see steer_speed_kmh)"
    dynamics = Dynamics(
        wheelbase_m=wheelbase, cg_height_m=gc + ride_cg, front_weight_fraction=front,
        aero_front_fraction=aero_front, yaw_inertia_kgm2=izz, tyre_b=b_f, tyre_b_rear=b_r,
        tyre_load_sensitivity=0.0, tyre_c=c, tyre_e=e, steer_max_rad=lock,
        steer_rate_radps=rate, steer_speed_kmh=(0.0,), steer_speed_factor=(1.0,),
        drive=drive, transmission="automatic", gear_ratios=tuple(gears), final_drive=final,
        wheel_radius_m=wheel_r, engine_rpm=tuple(float(r) for r in rpm), torque_shape=shape,
        shift_up_rpm=up, shift_down_rpm=down, shift_down_margin_mps=ROBOT_SHIFT_MARGIN_MPS,
        shift_time_s=si("Gearbox", "shift time", 0.2),
        brake_force_n=brake_n, brake_front_fraction=(forces[0] + forces[1]) / brake_n,
        track_width_m=track, roll_stiffness_front_fraction=roll_front,
        roll_centre_height_m=h_rc, tyre_mu=tyre_mu, aero_downforce_coefficient=total_c,
        tyre_load_factor_min=_mean(lf_min), tyre_load_factor_max=_mean(lf_max),
        tyre_operating_load_n=_mean(ops), differential=differential,
        differential_bias_ratio=bias, cornering_drag="slip-angle")
    order = [f.name for f in fields(Dynamics)]
    return dynamics, tuple((key, notes[key]) for key in order if key in notes)


def torcs_car(datadir: Path, name: str, wings_deg: tuple[float, float] | None = None
              ) -> TorcsCar:
    """The racingline vehicle of TORCS car `name` (e.g. 'car1-trb1'), with how each figure
    was found; `wings_deg` (front, rear), a setup's wing angles, replace the car's (within
    their range)."""
    path = _car_path(datadir, name)
    car = _read_params(path)
    if wings_deg is not None:
        for wing, angle, (lo, _, hi) in zip(WINGS, wings_deg, wing_ranges(datadir, name),
                                             strict=True):
            if wing in car:
                car[wing]["angle"] = repr(min(hi, max(lo, float(angle))))
    cat_name = car.get("Car", {}).get("category")
    cat = {}
    cat_path = datadir / "categories" / f"{cat_name}.xml" if cat_name else None
    if cat_path is not None and cat_path.exists():
        cat = _read_params(cat_path)

    def num(section: str, key: str, default: float | None = None) -> float:
        for src in (car, cat):
            val = src.get(section, {}).get(key)
            if val not in (None, ""):
                try:
                    return float(val)
                except ValueError:
                    pass
        if default is None:
            raise InputError(f"{path}: no '{section}/{key}'")
        return default

    notes = []
    mass = num("Car", "mass") + num("Car", "initial fuel", 0.0)
    notes.append(f"mass_kg = {mass:.1f}: Car/mass {num('Car', 'mass'):g} kg + initial fuel "
                 f"{num('Car', 'initial fuel', 0.0):g} (simuv2 adds the fuel to the mass)")
    width = num("Car", "overall width", num("Car", "body width", 1.9))
    notes.append(f"width_m = {width:g}: Car/overall width")
    wheels = ("Front Right Wheel", "Front Left Wheel", "Rear Right Wheel", "Rear Left Wheel")
    mus = [num(w, "mu", 1.0) for w in wheels]
    # engine: torque curve up to the rev limiter
    pts = sorted((num(k, "rpm"), num(k, "Tq")) for k in car if k.startswith("Engine/data points/")
                 and k.count("/") == 2)
    if len(pts) < 2:
        raise InputError(f"{path}: no engine torque curve (Engine/data points)")
    limit = num("Engine", "revs limiter", pts[-1][0])
    rpm = np.linspace(pts[0][0], min(limit, pts[-1][0]), 2000)
    torque = np.interp(rpm, [p[0] for p in pts], [p[1] for p in pts])
    power_engine = float(np.max(torque * rpm * 2.0 * math.pi / 60.0))
    gears = [k for k in car if re.fullmatch(r"Gearbox/gears/\d+", k)]
    ratios = tuple(num(k, "ratio") for k in sorted(gears, key=lambda k: int(k.split("/")[-1])))
    effs = [num(k, "efficiency", 1.0) for k in gears]
    diff = next((s for s in ("Rear Differential", "Front Differential", "Central Differential")
                 if s in car), None)
    e_diff = num(diff, "efficiency", 1.0) if diff else 1.0
    e_gear = float(np.mean(effs)) if effs else 1.0
    power = power_engine * e_gear * e_diff
    notes.append(f"power_kw = {power / 1000:.1f}: the torque curve's peak power "
                 f"{power_engine / 1000:.1f} kW (below the {limit:.0f} rpm limiter) x the gears' "
                 f"mean efficiency {e_gear:.3f} x the differential's {e_diff:.4f}")
    # aerodynamics
    area = num("Aerodynamics", "front area")
    cx = num("Aerodynamics", "Cx")
    body = 0.645 * cx * area
    wing_drag = wing_down = 0.0
    for w in ("Front Wing", "Rear Wing"):
        if w in car or w in cat:
            a_w = num(w, "area", 0.0)
            ang = math.radians(num(w, "angle", 0.0))
            wing_drag += TORCS_RHO * a_w * math.sin(ang)
            wing_down += 4.0 * TORCS_RHO * a_w * math.sin(ang)
    heights = [num(w, "ride height", 100.0) / 1000.0 for w in wheels]
    hm = 2.0 * math.exp(-3.0 * (1.5 * sum(heights)) ** 4)
    lift = (num("Aerodynamics", "front Clift", 0.0) * hm,
            num("Aerodynamics", "rear Clift", 0.0) * hm)
    ground = lift[0] + lift[1]
    c_d = 2.0 * (body + wing_drag) / (RHO * area)
    notes.append(f"frontal_area_m2 = {area:g}: Aerodynamics/front area")
    notes.append(f"drag_coefficient = {c_d:.4f}: drag {body + wing_drag:.4f} v^2 N (body "
                 f"0.645 Cx A = {body:.4f}, wings {wing_drag:.4f}) = rho S c_d / 2")
    xf = num("Front Axle", "xpos", 1.3)
    xr = num("Rear Axle", "xpos", -1.3)
    # each axle's share of the downforce (lever rule about the axles), the static loads
    front_down = lift[0]
    for w in ("Front Wing", "Rear Wing"):
        if w in car or w in cat:
            k = 4.0 * TORCS_RHO * num(w, "area", 0.0) * math.sin(math.radians(num(w, "angle", 0.0)))
            share = min(1.0, max(0.0, (num(w, "xpos", 0.0) - xr) / (xf - xr)))
            front_down += k * share
    down = (front_down, wing_down + ground - front_down)
    front_share = num("Car", "front-rear weight repartition", 0.5)
    mu_eq, c_df, fit = _grip_fit(num, wheels, mass, num("Car", "mass") * 9.81, front_share,
                                 down, area, power, body + wing_drag)
    notes.append(f"mu = {mu_eq:.4f}, downforce_coefficient = {c_df:.4f}: fitted to the four "
                 f"tyres' grip over {fit}: simuv2's tyre gives mu x (lf_min + (lf_max - "
                 "lf_min) exp(lf_K F_z / F_op)) x F_z x the camber's (1 + 0.05 sin(-18 camber))"
                 f" (wheel.cpp), with the downforce {wing_down + ground:.4f} v^2 N (wings "
                 f"{wing_down:.4f}, ground effect {ground:.4f} at the static ride heights, hm = "
                 f"{hm:.3f}; {down[0]:.4f} on the front axle) on the static loads "
                 f"({front_share:g} front); the tyres' own mu ({', '.join(f'{m:g}' for m in mus)}"
                 ") falls with load, so the fit trades mu for downforce; the track's surface "
                 "friction multiplies it (mu_scale)")
    numbers = _merge_numbers(_read_numbers(path), _read_numbers(cat_path) if cat else {})
    dynamics, dynamics_notes = _torcs_dynamics(_Figures(path, numbers, car, cat), down)
    vehicle = Vehicle(name, width, mass, mu_eq, power / 1000.0, area, c_d, c_df,
                      dynamics=dynamics)
    return TorcsCar(name, vehicle, tuple(notes), ratios, xf - xr, dynamics, dynamics_notes)


def vehicle_file(name: str, vehicle: Vehicle, notes: list[str] | tuple[str, ...],
                 dynamics_notes: tuple[tuple[str, str], ...] = ()) -> str:
    """The vehicle file (TOML) of `racingline torcs car` for TORCS car `name`: the notes on
    where its figures come from as comments, the vehicle's keys, then its `[dynamics]` table
    (where it has one) with each key's note from `dynamics_notes` (key, note) above it."""
    lines = [f"# from TORCS car {name} (racingline torcs car)"]
    lines += [f"# {n}" for n in notes]
    for key, value in vehicle.to_dict().items():
        if key == "dynamics":
            continue
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
    if vehicle.dynamics is not None:
        said = dict(dynamics_notes)
        lines += ["", "# the simulator's and the car model's data, from the car's XML with "
                  "simuv2 1.3.7's formulas", "[dynamics]"]
        for key, value in vehicle.dynamics.to_dict().items():
            if key in said:
                lines += [f"# {line}" for line in textwrap.wrap(f"{key}: {said[key]}", 93)]
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(value: str | float | tuple[float, ...]) -> str:
    """A [dynamics] value as TOML: a string quoted, a number as Python writes it (which reads
    back to the same float), a tuple as an array."""
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(repr(float(x)) for x in value) + "]"
    return repr(float(value))


SPRING_FACTOR = 2.0  # racingline's setup: the suspension springs this much stiffer


def race_setup(datadir: Path, name: str, spring_factor: float = SPRING_FACTOR,
               wings_deg: tuple[float, float] | None = None) -> str:
    """racingline's car setup for TORCS car `name`, as the params XML a robot hands TORCS
    (which merges it over the car's own figures): every suspension spring `spring_factor`
    times stiffer, at most its range's maximum. With the default springs the downforce at
    top speed (car1-ow1: over 20 kN at 85 m/s) or a bump compresses a suspension fully;
    simuv2 then counts damage (TORCS's own robots take 1 to 95 points so on eroad,
    ruudskogen, e-track-4 in car1-ow1). The point mass's figures do not change: the springs
    act only through the ride height's ground effect under load, which it does not model.
    `wings_deg` (front, rear) sets the wings' angles, within their range (`torcs_car` with
    the same angles is the point mass of that setup)."""
    root = _xml_root(_car_path(datadir, name))
    sections = []
    for sec in root.iter("section"):
        if not sec.get("name", "").endswith(" Suspension"):
            continue
        for att in sec.findall("attnum"):
            if att.get("name") == "spring":
                val = float(att.get("val")) * spring_factor
                if att.get("max") is not None:
                    val = min(val, float(att.get("max")))
                sections.append(f'  <section name="{sec.get("name")}">\n    <attnum '
                                f'name="spring" unit="{att.get("unit", "lbs/in")}" '
                                f'val="{val:g}"/>\n  </section>')
    if wings_deg is not None:
        for wing, angle, (lo, _, hi) in zip(WINGS, wings_deg, wing_ranges(datadir, name),
                                             strict=True):
            if lo < hi:
                sections.append(f'  <section name="{wing}">\n    <attnum name="angle" '
                                f'unit="deg" val="{min(hi, max(lo, float(angle))):g}"/>\n'
                                '  </section>')
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<params name="{name}" type="template">\n' + "\n".join(sections) + "\n</params>\n")


@dataclass(frozen=True)
class Identified:
    """Power and drag identified from full-throttle telemetry: m a_x = P / v - k v^2 fitted by
    least squares (the point mass's own model), over `samples` samples."""

    power_kw: float
    drag_n_per_v2: float
    samples: int
    rms_mps2: float

    def vehicle(self, vehicle: Vehicle) -> Vehicle:
        """The vehicle with this power and drag (drag as its c_d on its frontal area)."""
        c_d = 2.0 * self.drag_n_per_v2 / (RHO * vehicle.frontal_area_m2)
        return vehicle.replace(power_kw=self.power_kw, drag_coefficient=c_d)


def identify_power_drag(tele: dict[str, np.ndarray], vehicle: Vehicle,
                        min_speed_mps: float = 25.0, min_gear: int = 3,
                        slope: np.ndarray | None = None) -> Identified | None:
    """Fit m a_x = P / v - k v^2 on the samples at full throttle, no brake, little cornering,
    in one gear over three samples (no shift), at least `min_gear` and `min_speed_mps` (above
    where the wheels spin); with the road's `slope` (dz/ds) at each sample, its share of
    gravity is taken out first (m (a_x + g dz/ds)), so that hills do not bias the fit. On
    short straights P and k trade against each other (car1-trb1's k fits at 0.40-0.59 over
    five tracks against its derived 0.674), but the pair fits the accelerations at the speeds
    driven, which is what a plan needs: fitting P alone with the derived k planned car1-ow1
    0.2-2 s slower on e-track-3, e-track-4 and forza. None when fewer than 30 samples qualify
    or the fit is not physical (P or k not positive)."""
    g = tele["gear"]
    same = np.concatenate([[False], g[1:] == g[:-1]]) & np.concatenate([g[1:] == g[:-1], [False]])
    sel = ((tele["throttle"] >= 0.999) & (tele["brake"] == 0) & (np.abs(tele["ay_mps2"]) < 2.0)
           & same & (g >= min_gear) & (tele["v_mps"] > min_speed_mps) & (tele["t_s"] > 5.0))
    if sel.sum() < 30:
        return None
    v = tele["v_mps"][sel]
    ax = tele["ax_mps2"][sel]
    if slope is not None:
        ax = ax + G * np.asarray(slope, dtype=np.float64)[sel]
    f = vehicle.mass_kg * ax
    a = np.column_stack([1.0 / v, -v * v])
    coef, *_ = np.linalg.lstsq(a, f, rcond=None)
    if not (coef[0] > 0 and coef[1] > 0):
        return None
    rms = float(np.sqrt(np.mean((a @ coef - f) ** 2))) / vehicle.mass_kg
    return Identified(float(coef[0]) / 1000.0, float(coef[1]), int(sel.sum()), rms)
