"""The car's own lap-time model (racingline.envelope, model="car"): its envelope against the
physics it tabulates, against the point mass where their assumptions meet, its gradient, its
optimum, the simulator's quasi-steady limit and its one-line errors."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import circle

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.dynamics import dynamics_for
from racingline.envelope import car_envelope
from racingline.optimize import optimize
from racingline.optimize.gradient import TimeGradient
from racingline.optimize.problem import LineProblem
from racingline.sim.drive import drive
from racingline.sim.limit import limit_lap_time_s
from racingline.vehicle import G

CARS = ("formula", "gt", "road")


def _car(name: str = "gt", vehicle: dict | None = None, **dyn) -> Vehicle:
    v = Vehicle.preset(name)
    if vehicle:
        v = v.replace(**vehicle)
    return v.replace(dynamics=replace(dynamics_for(v), **dyn))


def _matched(name: str) -> Vehicle:
    """The car with the point mass's assumptions: no load transfer, every wheel driven, the
    downforce split as the weight, constant power, brakes beyond the grip, tyres without
    cornering drag."""
    v = Vehicle.preset(name)
    d = dynamics_for(v)
    return _car(name, cg_height_m=1e-6, drive="all", transmission="cvt", cornering_drag="none",
                aero_front_fraction=d.front_weight_fraction,
                brake_front_fraction=d.front_weight_fraction, brake_force_n=1e7)


@pytest.mark.parametrize("name", CARS)
def test_matched_car_is_the_point_mass_up_to_its_drag(name):
    """With the point mass's assumptions the car's limits are the friction circle: the same
    cornering grip mu (g + k_df v^2) but for the force that holds the drag, the same traction
    and braking; so on a real line its lap is the point mass's or a little slower, never
    faster: the point mass compares the drive net of drag with the grip, the car the drive
    (the tyres also push the drag), which costs the draggy formula car most (2 % on club)."""
    car = _matched(name)
    env = car_envelope(car)
    for v in (5.0, 30.0, 60.0):
        ag = car.mu * (G + car.k_downforce * v * v)
        drag = car.k_drag * v * v
        assert env.ay_max_mps2(v) == pytest.approx(math.sqrt(ag * ag - drag * drag), rel=1e-4)
        acc, dec = env.ax_limits_mps2(v, 0.0)
        assert dec == pytest.approx(ag + drag, rel=1e-4)
        assert acc == pytest.approx(min(car.power_per_mass / v, ag) - drag, rel=1e-4, abs=1e-6)
        _, dec_half = env.ax_limits_mps2(v, 0.6 * ag)
        assert dec_half == pytest.approx(0.8 * ag + drag, rel=1e-3)
    pts = optimize(builtin_track("club"), car).points
    pm = lap_time(pts, car).time_s
    t_car = lap_time(pts, car, model="car").time_s
    assert pm <= t_car <= pm * 1.025


def test_circle_at_its_steady_limit():
    """On a circle the flying lap runs at the steady cornering limit v^2 / R = ay_max(v)."""
    car = Vehicle.preset("gt")
    env = car_envelope(car)
    radius = 100.0
    lo, hi = 1.0, 80.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid * mid / radius < env.ay_max_mps2(mid) else (lo, mid)
    lap = lap_time(circle(radius, 2000), car, model="car")
    v_limit = 0.5 * (lo + hi)
    assert float(np.median(lap.v_mps)) == pytest.approx(v_limit * math.sqrt(math.cos(
        math.pi / 2000) ** -1), rel=2e-3)
    assert lap.time_s == pytest.approx(2 * math.pi * radius / v_limit, rel=2e-3)


def test_envelope_physics():
    """Each effect moves the limits the way it must: a higher centre of gravity costs grip
    while braking in a corner, more weight on the driven rear axle gives more traction, all
    wheels driven more still, a load-sensitive tyre loses cornering grip to the lateral
    transfer (more with a higher centre of gravity), and the rev limiter sets the top speed."""
    base = _car("gt")
    e = car_envelope(base)
    high = car_envelope(_car("gt", cg_height_m=0.55))
    ay = 0.7 * e.ay_max_mps2(30.0)
    assert high.ax_limits_mps2(30.0, ay)[1] < e.ax_limits_mps2(30.0, ay)[1]
    strong = {"power_kw": 2000.0}  # so that the tyres, not the engine, limit
    e_strong = car_envelope(_car("gt", strong))
    rear = car_envelope(_car("gt", strong, front_weight_fraction=0.40))
    assert rear.ax_limits_mps2(10.0)[0] > e_strong.ax_limits_mps2(10.0)[0]
    awd = car_envelope(_car("gt", strong, drive="all"))
    assert awd.ax_limits_mps2(10.0)[0] > rear.ax_limits_mps2(10.0)[0]
    sens = dict(tyre_load_factor_min=0.8, tyre_load_factor_max=1.6)
    loaded = car_envelope(_car("gt", **sens))
    loaded_high = car_envelope(_car("gt", cg_height_m=0.55, **sens))
    assert loaded_high.ay_max_mps2(30.0) < loaded.ay_max_mps2(30.0) < e.ay_max_mps2(30.0)
    # a low top gear: the top speed is where the engine reaches its last rpm
    d = dynamics_for(base)
    short = _car("gt", final_drive=6.0)
    v_red = d.engine_rpm[-1] * 2 * math.pi / 60 * d.wheel_radius_m / (d.gear_ratios[-1] * 6.0)
    assert car_envelope(short).v_top_mps == pytest.approx(v_red, rel=2e-3)


@pytest.mark.parametrize("mode", ["flying", "standing"])
def test_gradient_matches_finite_differences(mode):
    """mintime's adjoint through the envelope's interpolation: the exact estimate at eps = 0
    and central differences of the smoothed one."""
    track = builtin_track("club").take(np.arange(0, builtin_track("club").n, 3))
    car = Vehicle.preset("formula")
    problem = LineProblem(track, car, mode=mode, model="car")
    grad = TimeGradient(problem)
    rng = np.random.default_rng(1)
    lo, hi = problem.bounds
    o = lo + (hi - lo) * (0.3 + 0.4 * rng.random(problem.n))
    t0, _ = grad(o, 0.0)
    assert t0 == pytest.approx(problem.evaluate(o), rel=1e-12)
    t, g = grad(o, 0.1)
    h = 1e-5
    for i in rng.choice(problem.n, 12, replace=False):
        e = np.zeros(problem.n)
        e[i] = h
        fd = (grad(o + e, 0.1)[0] - grad(o - e, 0.1)[0]) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=2e-3, abs=2e-5 * abs(t))


@pytest.mark.parametrize("name", CARS)
def test_car_line_is_faster_for_the_car(name):
    """mintime under the car model finds a line the car model times faster than the point
    mass's optimum (and the point mass times slower: each line is best for its own model)."""
    track = builtin_track("club")
    car = Vehicle.preset(name)
    pm = optimize(track, car)
    own = optimize(track, car, model="car")
    assert own.lap.model == "car" and own.summary()["model"] == "car"
    assert own.lap.time_s == pytest.approx(lap_time(own.points, car, model="car").time_s)
    assert own.lap.time_s < lap_time(pm.points, car, model="car").time_s
    assert lap_time(own.points, car).time_s > pm.lap.time_s


@pytest.mark.parametrize("name", CARS)
def test_simulator_limit_agrees_with_the_car_model(name):
    """The simulated car's quasi-steady limit computed vertex by vertex from its own force
    laws (sim/limit.py, with the yaw moment) is the car model's lap within 1 %, while the
    point mass is faster than both (by 1.3-4 %)."""
    track = builtin_track("club")
    car = Vehicle.preset(name)
    pts = optimize(track, car.widened(0.6), model="car").points
    t_car = lap_time(pts, car, model="car").time_s
    assert limit_lap_time_s(pts, car) == pytest.approx(t_car, rel=0.005)
    assert lap_time(pts, car).time_s < 0.995 * t_car


def test_mu_scale_scales_the_tyres():
    """A track's grip scale multiplies the car's tyre limits: less grip, a slower lap; a scale
    of 1 is the car's own."""
    track = builtin_track("club")
    car = Vehicle.preset("gt")
    base = lap_time(track.xy, car, model="car").time_s
    assert lap_time(track.xy, car, model="car", mu_scale=np.ones(track.n)).time_s == base
    assert lap_time(track.xy, car, model="car", mu_scale=np.full(track.n, 0.8)).time_s > base


@pytest.mark.parametrize(("dyn", "key"), [
    ({"cg_height_m": 1.4}, "cg_height_m"),
    ({"cg_height_m": 1.2, "drive": "rear", "front_weight_fraction": 0.3}, "cg_height_m"),
    ({"roll_centre_height_m": 0.6}, "roll_centre_height_m"),
    ({"tyre_load_factor_min": 1.2, "tyre_load_factor_max": 1.6}, "tyre_load_factor_min"),
    ({"roll_stiffness_front_fraction": 1.5}, "roll_stiffness_front_fraction"),
    ({"track_width_m": -1.0}, "track_width_m"),
])
def test_non_physical_dynamics_is_a_one_line_error(dyn, key):
    with pytest.raises(InputError) as err:
        car_envelope(_car("gt", **dyn))
    assert key in str(err.value) and "\n" not in str(err.value)


def test_unknown_model_is_a_one_line_error():
    with pytest.raises(InputError, match="unknown model 'bicycle'"):
        lap_time(circle(100.0, 100), Vehicle.preset("gt"), model="bicycle")
    with pytest.raises(InputError, match="unknown model"):
        optimize(builtin_track("club"), Vehicle.preset("gt"), model="bicycle")


@pytest.mark.parametrize("name", CARS)
def test_tyres_cornering_drag_is_what_the_simulated_car_feels(name):
    """The tyres' cornering drag (|F_y| sin a at the Magic Formula's slip angle, the default
    `cornering_drag`) is in the car model: without it the model is 1.2-4.3 % faster on club
    than the tracking driver's best of 8 learned laps in the simulator (whose tyres have it),
    with it within 1.5 % (0.8-1.0 %)."""
    track = builtin_track("club")
    car = Vehicle.preset(name)
    assert dynamics_for(car).cornering_drag == "slip-angle"
    pts = optimize(track, car.widened(0.6), model="car").points
    best = drive(track, car, pts, laps=8).best_lap_s
    with_drag = lap_time(pts, car, model="car").time_s
    without = lap_time(pts, _car(name, cornering_drag="none"), model="car").time_s
    assert without < with_drag
    assert best == pytest.approx(with_drag, rel=0.015)
    assert best > without * 1.01
