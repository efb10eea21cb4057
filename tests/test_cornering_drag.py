"""The tyres' cornering drag in the car model (`[dynamics] cornering_drag = "slip-angle"`):
each axle's side force at the slip angle its Magic Formula needs for it resists the motion
by |F_y| sin a (`tyre.slip_drag`); "none" leaves it out."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from racingline import InputError, Vehicle
from racingline.dynamics import dynamics_for, dynamics_from_dict
from racingline.envelope import car_envelope
from racingline.kernels.envelope import E_DV2, engine
from racingline.tyre import slip_drag
from racingline.vehicle import RHO, G

NF = 17


def _car(**dyn) -> Vehicle:
    v = Vehicle.preset("gt")
    return v.replace(dynamics=replace(dynamics_for(v), **dyn))


def _drag(car: Vehicle, v: float, ay: float) -> float:
    """|F_y| sin a summed over the axles, per unit mass, at the loads of steady cornering:
    the gt car's peak force is mu F_z (no load factor), its stiffness factor B (F_z0 /
    F_z)^q as the simulator's tyres."""
    d = car.dynamics
    m, w, L = car.mass_kg, v * v, d.wheelbase_m
    lr, lf = L * d.front_weight_fraction, L * (1.0 - d.front_weight_fraction)
    kdf = 0.5 * RHO * car.frontal_area_m2 * car.downforce_coefficient
    out = 0.0
    for share, aero, b0 in ((lr, d.aero_front_fraction, d.tyre_b),
                            (lf, 1.0 - d.aero_front_fraction, d.tyre_b_rear)):
        fz0 = m * G * share / L
        fz = fz0 + kdf * w * aero
        b = b0 * (fz0 / fz) ** d.tyre_load_sensitivity
        out += slip_drag(m * ay * share / L, car.mu * fz, b, d.tyre_c, d.tyre_e)
    return out / m


def test_none_is_the_envelope_without_it():
    """"none" leaves the drag out: the tyres' force and the engine's as before (the
    benchmark's figures of the car model before the drag)."""
    plain = car_envelope(_car(cornering_drag="none"))
    for v in (20.0, 50.0):
        ay = 0.5 * plain.ay_max_mps2(v)
        fe = engine(plain.table, v * v)[0]
        assert plain.ax_limits_mps2(v, ay)[0] <= fe - plain.vehicle.k_drag * v * v + 1e-12


def test_drag_where_the_engine_limits():
    """At full throttle in a corner (the engine, not the tyres, limiting) the car gains that
    much less speed; straight ahead nothing changes."""
    plain = car_envelope(_car(cornering_drag="none"))
    drag = car_envelope(_car(cornering_drag="slip-angle"))
    for j, i in ((70, 4), (100, 6), (120, 8)):  # the engine limits, no up-shift's band
        v = math.sqrt(j * drag.table[E_DV2])
        ay = drag.ay_max_mps2(v) * math.sqrt(i / (NF - 1))
        fe = engine(drag.table, v * v)[0]
        kd = drag.vehicle.k_drag * v * v
        assert plain.ax_limits_mps2(v, ay)[0] == pytest.approx(fe - kd, rel=1e-9)  # engine
        assert drag.ax_limits_mps2(v, ay)[0] == pytest.approx(fe - kd - _drag(drag.vehicle, v, ay),
                                                              rel=1e-9)
        for k in (0, 1):
            assert drag.ax_limits_mps2(v, 0.0)[k] == pytest.approx(
                plain.ax_limits_mps2(v, 0.0)[k], rel=1e-12)


def test_drag_slows_and_costs_cornering():
    """The drag adds to the brakes' deceleration, and the steady cornering limit is a little
    lower (the driven axle also pushes against it). (A car whose braking limit is the friction
    ellipse, linear in f^2 in the table: no load transfer, the downforce split as the weight,
    brakes beyond the grip.)"""
    flat = {"cg_height_m": 1e-6, "brake_force_n": 1e7, "aero_front_fraction": 0.46}
    plain = car_envelope(_car(cornering_drag="none", **flat))
    drag = car_envelope(_car(cornering_drag="slip-angle", **flat))
    assert drag.dynamics.front_weight_fraction == 0.46
    for j in (15, 60):
        v = math.sqrt(j * drag.table[E_DV2])
        assert drag.ay_max_mps2(v) < plain.ay_max_mps2(v)
        assert drag.ay_max_mps2(v) > 0.95 * plain.ay_max_mps2(v)
        ay = drag.ay_max_mps2(v) * math.sqrt(6 / (NF - 1))  # a node of the drag's table
        extra = drag.ax_limits_mps2(v, ay)[1] - plain.ax_limits_mps2(v, ay)[1]
        assert extra == pytest.approx(_drag(drag.vehicle, v, ay), rel=1e-3)


def test_bad_value_is_a_one_line_error():
    with pytest.raises(InputError) as err:
        dynamics_from_dict({"cornering_drag": "yes"}, "car.toml")
    msg = str(err.value)
    assert "cornering_drag" in msg and "car.toml" in msg and "\n" not in msg
