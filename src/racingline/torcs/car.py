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

`race_setup` is racingline's car setup for a race: the suspension springs stiffer.

The model is a point mass; TORCS's car has load transfer, tyre slip and a driver that needs a
margin. **Calibration** runs test laps with racingline's robot on the car's own line and keeps
the largest grip (a factor on mu and downforce) whose laps stay clean (no damage, the car
inside the edges, all laps completed): the effective mu of the car as TORCS simulates it with
this driver.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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


@dataclass(frozen=True)
class TorcsCar:
    """A TORCS car's figures (SI) and the racingline vehicle made of them."""

    name: str
    vehicle: Vehicle
    notes: tuple[str, ...]
    gear_ratios: tuple[float, ...]
    wheelbase_m: float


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
    if cat_name and (datadir / "categories" / f"{cat_name}.xml").exists():
        cat = _read_params(datadir / "categories" / f"{cat_name}.xml")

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
    vehicle = Vehicle(name, width, mass, mu_eq, power / 1000.0, area, c_d, c_df)
    return TorcsCar(name, vehicle, tuple(notes), ratios, xf - xr)


def vehicle_file(name: str, vehicle: Vehicle, notes: list[str] | tuple[str, ...]) -> str:
    """The vehicle file (TOML) of `racingline torcs car` for TORCS car `name`: the notes on
    where its figures come from as comments, then the vehicle's keys (no [dynamics] table:
    `Vehicle.from_dict`'s default)."""
    lines = [f"# from TORCS car {name} (racingline torcs car)"]
    lines += [f"# {n}" for n in notes]
    for key, value in vehicle.to_dict().items():
        if key == "dynamics":
            continue
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
    return "\n".join(lines) + "\n"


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
