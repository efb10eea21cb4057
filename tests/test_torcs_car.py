"""The TORCS car's `[dynamics]` (issue 17, item 3): `torcs_car` maps the car's XML to the
simulator's and the car model's data with simuv2 1.3.7's formulas. Each figure of car1-trb1
and car1-ow1 (the two classes racingline races) is computed again here by hand from the XML,
with the units written out (mm, in, cm2, kPa, deg, %); the table goes through `vehicle_file`
and back; a car whose XML lacks a figure is a one-line error naming the file and the key.

They need TORCS's data (`apt-get install torcs`): without it they skip, under CI they fail
(`torcs_helpers`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from torcs_helpers import need_torcs, set_up_torcs

from racingline.dynamics import Dynamics, dynamics_from_dict
from racingline.errors import InputError
from racingline.torcs.install import DATADIR

CARS = ("car1-trb1", "car1-ow1")
WHEELS = ("Front Right", "Front Left", "Rear Right", "Rear Left")
G = 9.80665


def _xml(name: str) -> dict[str, dict[str, str]]:
    """The car's XML (its own file, not the category's) as {section path: {name: val}}."""
    root = ET.fromstring(_strip_doctype(_car_xml(name).read_text()))
    out: dict[str, dict[str, str]] = {}

    def walk(node, prefix):
        for sec in node.findall("section"):
            path = f"{prefix}/{sec.get('name')}" if prefix else sec.get("name")
            out[path] = {a.get("name"): a.get("val") for a in sec}
            walk(sec, path)

    walk(root, "")
    return out


def _strip_doctype(text: str) -> str:
    """The XML without its DOCTYPE line (it names a DTD that is not installed)."""
    start = text.index("<!DOCTYPE")
    return text[:start] + text[text.index(">", start) + 1:]


def _car_xml(name: str) -> Path:
    return DATADIR / "cars" / name / f"{name}.xml"


@pytest.fixture(scope="module")
def made():
    need_torcs(build=False)
    from racingline.torcs.car import torcs_car

    return {name: torcs_car(DATADIR, name) for name in CARS}


@pytest.mark.parametrize("name", CARS)
def test_dynamics_follow_the_xml_and_simuv2(made, name):
    x = _xml(name)
    d = made[name].dynamics
    assert made[name].vehicle.dynamics is d

    def num(section, key):
        return float(x[section][key])

    # geometry: the axles' xpos, the wheels' ypos, the weight repartition
    xf, xr = num("Front Axle", "xpos"), num("Rear Axle", "xpos")
    assert d.wheelbase_m == pytest.approx(xf - xr, abs=1e-12)
    front = num("Car", "front-rear weight repartition")
    assert d.front_weight_fraction == front
    ypos = [num(f"{w} Wheel", "ypos") for w in WHEELS]
    assert d.track_width_m == pytest.approx(((ypos[1] - ypos[0]) + (ypos[3] - ypos[2])) / 2)
    # the centre of gravity: GC height above the floor + the ride height (mm) under it
    ride = [num(f"{w} Wheel", "ride height") / 1000 for w in WHEELS]
    ride_cg = (ride[2] + ride[3]) / 2 + ((ride[0] + ride[1]) / 2 - (ride[2] + ride[3]) / 2) * front
    assert d.cg_height_m == pytest.approx(num("Car", "GC height") + ride_cg)
    # car.cpp's I_z = m (w^2 + (k l)^2) / 12, the mass without the fuel
    m, k = num("Car", "mass"), num("Car", "mass repartition coefficient")
    izz = m * (num("Car", "body width") ** 2 + (k * num("Car", "body length")) ** 2) / 12
    assert d.yaw_inertia_kgm2 == pytest.approx(izz)
    # roll stiffness per axle: t^2 / 2 k b^2 (springs, bellcrank b) + t^2 k_bar b
    tracks = (ypos[1] - ypos[0], ypos[3] - ypos[2])
    roll = []
    for axle, bar in enumerate(("Front Anti-Roll Bar", "Rear Anti-Roll Bar")):
        s = x[f"{WHEELS[2 * axle]} Suspension"]
        assert x[f"{WHEELS[2 * axle + 1]} Suspension"]["spring"] == s["spring"]
        b = float(s["bellcrank"])
        roll.append(tracks[axle] ** 2 * (float(s["spring"]) * b * b / 2
                                         + float(x[bar]["spring"]) * b))
    assert d.roll_stiffness_front_fraction == pytest.approx(roll[0] / sum(roll))
    # the drivetrain: gearbox ratios, the rear differential's ratio, the driven wheels
    gears = [num(f"Gearbox/gears/{i}", "ratio") for i in range(1, 9)
             if f"Gearbox/gears/{i}" in x]
    assert d.gear_ratios == tuple(gears) and len(gears) >= 6
    assert x["Drivetrain"]["type"] == "RWD" and d.drive == "rear"
    assert d.final_drive == num("Rear Differential", "ratio")
    radius = [num(f"{w} Wheel", "rim diameter") * 0.0254 / 2
              + num(f"{w} Wheel", "tire width") / 1000 * num(f"{w} Wheel",
                                                            "tire height-width ratio")
              for w in WHEELS]
    assert d.wheel_radius_m == pytest.approx(radius[2])
    assert d.shift_time_s == num("Gearbox", "shift time")
    assert d.transmission == "automatic"
    # the engine from the tickover to the rev limiter, relative to its peak torque
    pts = sorted((num(s, "rpm"), num(s, "Tq")) for s in x if s.startswith(
        "Engine/data points/"))
    limiter, tickover = num("Engine", "revs limiter"), num("Engine", "tickover")
    assert d.engine_rpm[0] == tickover and d.engine_rpm[-1] == limiter
    peak = max(t for r, t in pts if tickover <= r <= limiter)
    inner = [(r, t) for r, t in pts if tickover < r < limiter]
    assert d.engine_rpm[1:-1] == tuple(r for r, _ in inner)
    assert d.torque_shape[1:-1] == pytest.approx([t / peak for _, t in inner])
    assert max(d.torque_shape) == 1.0
    # racingline's robot shifts up at 95 % of the rev limiter
    assert d.shift_up_rpm == pytest.approx(0.95 * limiter)
    assert d.engine_rpm[0] < d.shift_down_rpm < d.shift_up_rpm * gears[1] / gears[0]
    # brakes: torque d/2 x A x mu x pressure (kPa) x repartition, over each wheel's radius
    rep = num("Brake System", "front-rear brake repartition")
    p = num("Brake System", "max pressure") * 1000
    force = []
    for i, w in enumerate(WHEELS):
        b = x[f"{w} Brake"]
        tq = (float(b["disk diameter"]) / 1000 / 2 * float(b["piston area"]) * 1e-4
              * float(b["mu"]) * p * (rep if i < 2 else 1 - rep))
        force.append(tq / radius[i])
    assert d.brake_force_n == pytest.approx(sum(force))
    assert d.brake_front_fraction == pytest.approx((force[0] + force[1]) / sum(force))
    assert d.brake_front_fraction > rep  # larger front disks and pistons
    # steering: the lock (deg) and the rate (deg/s), no speed curve in simuv2
    assert d.steer_max_rad == pytest.approx(math.radians(num("Steer", "steer lock")))
    assert d.steer_rate_radps == pytest.approx(math.radians(num("Steer", "max steer speed")))
    assert d.steer_speed_factor == (1.0,)
    # tyres: C = 2 - asin(dynamic friction) 2 / pi, B = stiffness / C, E = 0.7 (simuv2's
    # default: neither car sets its elasticity factor), lfMin 0.8, lfMax 1.6, opLoad 1.2 x
    # the static load without the fuel (mean of the four wheels: m g / 4)
    wheel = x["Front Right Wheel"]
    c = 2 - math.asin(float(wheel["dynamic friction"]) / 100) * 2 / math.pi
    assert d.tyre_c == pytest.approx(c)
    assert d.tyre_b == pytest.approx(float(wheel["stiffness"]) / c)
    assert d.tyre_b_rear == pytest.approx(float(x["Rear Right Wheel"]["stiffness"]) / c)
    assert "elasticity factor" not in wheel and d.tyre_e == 0.7
    assert (d.tyre_load_factor_min, d.tyre_load_factor_max) == (0.8, 1.6)
    assert d.tyre_operating_load_n == pytest.approx(1.2 * m * G / 4)
    assert d.tyre_load_sensitivity == 0.0
    # the downforce's front share at the static ride heights: ground effect on the axles,
    # each wing's 4 x 1.23 A sin(angle) by the lever rule
    hm = 2 * math.exp(-3 * (1.5 * sum(ride)) ** 4)
    down_f = num("Aerodynamics", "front Clift") * hm
    down = (num("Aerodynamics", "front Clift") + num("Aerodynamics", "rear Clift")) * hm
    for wing in ("Front Wing", "Rear Wing"):
        kw = 4 * 1.23 * num(wing, "area") * math.sin(math.radians(num(wing, "angle")))
        down += kw
        down_f += kw * min(1.0, max(0.0, (num(wing, "xpos") - xr) / (xf - xr)))
    assert d.aero_front_fraction == pytest.approx(down_f / down)
    # the car model's own downforce: the physical one, rho S c_df / 2 (rho 1.2041, S the front
    # area in m2), not the point mass's fit
    area = num("Aerodynamics", "front area")
    assert d.aero_downforce_coefficient == pytest.approx(2 * down / (1.2041 * area))
    # the lateral transfer's lever: the axles' roll center heights weighted by their
    # cornering shares (simuv2's roll moment F_y x rollCenter)
    lever = (num("Front Axle", "roll center height") * front
             + num("Rear Axle", "roll center height") * (1 - front))
    assert d.cg_height_m - d.roll_centre_height_m == pytest.approx(lever)
    # the car model's tyre mu: the wheels' mu x camber (deg) x the semi-pro slip bonus
    # 1 + 0.3 s at the magic formula's peak: C atan(B s (1 - E) + E atan(B s)) = pi / 2
    own = []
    for w in WHEELS:
        wx = x[f"{w} Wheel"]
        cw = 2 - math.asin(float(wx["dynamic friction"]) / 100) * 2 / math.pi
        bw = float(wx["stiffness"]) / cw
        slip = np.linspace(1e-5, 1.0, 200001)
        bx = bw * slip
        peak = slip[np.argmax(np.sin(cw * np.arctan(bx * 0.3 + 0.7 * np.arctan(bx))))]
        camber = 1 + 0.05 * math.sin(-math.radians(float(wx["camber"])) * 18)
        own.append(float(wx["mu"]) * camber * (1 + 0.3 * peak))
    assert d.tyre_mu == pytest.approx(sum(own) / 4, rel=1e-5)
    assert d.tyre_mu > made[name].vehicle.mu  # the fit folds the load factor in
    # the rear differential: LIMITED SLIP, which simuv2 splits as FREE below its slip
    # allowance and its locking torque: open, equal torques
    assert x["Rear Differential"]["type"] == "LIMITED SLIP"
    assert (d.differential, d.differential_bias_ratio) == ("open", 1.0)


@pytest.mark.parametrize("name", CARS)
def test_dynamics_pass_validation_and_are_physical(made, name):
    d = made[name].dynamics
    table = {k: list(v) if isinstance(v, tuple) else v for k, v in d.to_dict().items()}
    assert dynamics_from_dict(table, name) == d
    assert Dynamics(**d.to_dict()) == d
    assert set(table) == {f for f in Dynamics.__dataclass_fields__}
    mass = made[name].vehicle.mass_kg
    assert 0.1 < d.cg_height_m < 1.0
    assert 300.0 < d.yaw_inertia_kgm2 < 3000.0
    assert d.brake_force_n > mass * G
    assert 2.0 < d.wheelbase_m < 4.0 and 1.0 < d.track_width_m < 2.2
    assert 0.2 < d.aero_front_fraction < 0.8 and 0.2 < d.roll_stiffness_front_fraction < 0.8
    # every key explained, in the table's order
    keys = [k for k, _ in made[name].dynamics_notes]
    assert keys == list(table) and all(len(n) > 10 for _, n in made[name].dynamics_notes)


def test_point_mass_figures_are_unchanged(made):
    """The [dynamics] is added beside the point mass: its figures are those of its notes."""
    for name in CARS:
        v = made[name].vehicle
        notes = " ".join(made[name].notes)
        assert f"mass_kg = {v.mass_kg:.1f}" in notes and f"mu = {v.mu:.4f}" in notes
        assert f"downforce_coefficient = {v.downforce_coefficient:.4f}" in notes
        assert len(made[name].notes) == 6
        assert v == v.replace(dynamics=None)  # equality is the point mass's alone


def test_wings_move_the_aero_balance_alone(made):
    """A setup's wings (`wings_deg`) change the downforce's front share and its physical
    coefficient, nothing else."""
    from dataclasses import replace

    from racingline.torcs.car import torcs_car

    base = made["car1-ow1"].dynamics
    more_rear = torcs_car(DATADIR, "car1-ow1", (0.0, 35.0)).dynamics
    assert more_rear.aero_front_fraction < base.aero_front_fraction
    assert more_rear.aero_downforce_coefficient != base.aero_downforce_coefficient
    assert replace(more_rear, aero_front_fraction=base.aero_front_fraction,
                   aero_downforce_coefficient=base.aero_downforce_coefficient) == base


def test_vehicle_file_round_trip(made, tmp_path):
    from racingline.torcs.car import vehicle_file
    from racingline.vehicle import Vehicle

    for name in CARS:
        car = made[name]
        text = vehicle_file(name, car.vehicle, car.notes, car.dynamics_notes)
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        back = Vehicle.load(path)
        assert back == car.vehicle and back.dynamics == car.dynamics
        lines = text.splitlines()
        table = lines[lines.index("[dynamics]") + 1:]
        for key, _ in car.dynamics_notes:
            at = next(i for i, line in enumerate(table) if line.startswith(f"{key} = "))
            assert table[at - 1].startswith("#")
            above = next(i for i in range(at - 1, -1, -1) if table[i].startswith(f"# {key}:"))
            assert all(line.startswith("#") for line in table[above:at])


@pytest.mark.parametrize("section,key,expected", [
    ("Brake System", None, "Brake System/front-rear brake repartition"),
    ("Front Axle", None, "Front Axle/xpos"),
    ("Car", "GC height", "Car/GC height"),
    ("Steer", None, "Steer/steer lock"),
])
def test_missing_figure_is_a_one_line_error(tmp_path, section, key, expected):
    """A car (here car1-trb1 with no category to fall back on) whose XML lacks a figure the
    table needs: a one-line InputError naming the XML and the section/key."""
    need_torcs(build=False)
    from racingline.torcs.car import torcs_car

    text = _car_xml("car1-trb1").read_text()
    start = text.index(f'<section name="{section}">')
    end = text.index("</section>", start) + len("</section>")
    if key is None:
        text = text[:start] + text[end:]
    else:
        body = text[start:end]
        line_start = body.index(f'name="{key}"')
        cut_a = body.rindex("<attnum", 0, line_start)
        cut_b = body.index("/>", line_start) + 2
        text = text[:start] + body[:cut_a] + body[cut_b:] + text[end:]
    car_dir = tmp_path / "cars" / "car1-trb1"
    car_dir.mkdir(parents=True)
    (car_dir / "car1-trb1.xml").write_text(text)
    with pytest.raises(InputError) as err:
        torcs_car(tmp_path, "car1-trb1")
    msg = str(err.value)
    assert "\n" not in msg and str(car_dir / "car1-trb1.xml") in msg and expected in msg


def test_complete_car_without_category_gives_the_same_table(tmp_path, made):
    """car1-trb1's XML holds every figure itself: without its category the table is the
    same (the category only narrows the ranges, which the car's values are within)."""
    from racingline.torcs.car import torcs_car

    car_dir = tmp_path / "cars" / "car1-trb1"
    car_dir.mkdir(parents=True)
    (car_dir / "car1-trb1.xml").write_text(_car_xml("car1-trb1").read_text())
    assert torcs_car(tmp_path, "car1-trb1").dynamics == made["car1-trb1"].dynamics


def test_cli_writes_and_prints_the_table(tmp_path, capsys):
    from racingline.cli import main
    from racingline.torcs.car import torcs_car
    from racingline.vehicle import Vehicle

    torcs = set_up_torcs()
    out = tmp_path / "ow1.toml"
    assert main(["torcs", "car", "car1-ow1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    d = torcs_car(torcs.datadir, "car1-ow1").dynamics
    assert "[dynamics]" in printed and f"wheelbase_m = {d.wheelbase_m!r}" in printed
    assert Vehicle.load(out).dynamics == d
    assert "# brake_front_fraction: the front wheels' share" in out.read_text()


@pytest.mark.parametrize("kind,expected", [
    ("SPOOL", ("locked", None)), ("FREE", ("open", 1.0)), ("LIMITED SLIP", ("open", 1.0)),
    ("VISCOUS COUPLER", ("limited-slip", 19.0)),
])
def test_differential_types(tmp_path, kind, expected):
    """simuv2's differential types as the car model's: a SPOOL locked, FREE and LIMITED
    SLIP open, a VISCOUS COUPLER limited-slip with (1 - min torque bias) / min torque bias
    (simuv2's default 0.05: 19); NONE (no drive) a one-line error naming the key."""
    need_torcs(build=False)
    from racingline.torcs.car import torcs_car

    def made_with(value: str):
        text = _car_xml("car1-trb1").read_text()
        start = text.index('<section name="Rear Differential">')
        at = text.index('name="type"', start)
        val = text.index('val="', at) + len('val="')
        text = text[:val] + value + text[text.index('"', val):]
        car_dir = tmp_path / value / "cars" / "car1-trb1"
        car_dir.mkdir(parents=True)
        (car_dir / "car1-trb1.xml").write_text(text)
        return torcs_car(tmp_path / value, "car1-trb1")

    car = made_with(kind)
    d = car.dynamics
    assert d.differential == expected[0]
    if expected[1] is not None:
        assert d.differential_bias_ratio == pytest.approx(expected[1])
    assert dict(car.dynamics_notes)["differential"].startswith(f"Rear Differential/type {kind}")
    with pytest.raises(InputError) as err:
        made_with("NONE")
    assert "Rear Differential/type" in str(err.value) and "\n" not in str(err.value)
