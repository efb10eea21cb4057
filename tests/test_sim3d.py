"""The simulator on a 3-D road (sim/model.py `road`): gravity in the road plane, the weight on
the axles, the ground-plane motion; a drive on a banked oval follows the 3-D estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import circle

from racingline import Vehicle
from racingline.sim import drive, model
from racingline.track import Track
from racingline.vehicle import G

GT = Vehicle.preset("gt")


def _road(slope: float = 0.0, bank: float = 0.0, kv: float = 0.0, heading: float = 0.0):
    rd = np.zeros(model.N_ROAD)
    rd[model.RD_SLOPE], rd[model.RD_BANK], rd[model.RD_KV], rd[model.RD_HEADING] = \
        slope, bank, kv, heading
    return rd


def test_gravity_and_weight_on_a_sloped_banked_road():
    """Coasting straight along the track (no slip, no drag, no downforce): the car slows by
    g sin(slope) and is pulled down the banking by g cos(slope) sin(bank); its axles carry
    g cos(slope) cos(bank) of weight; over the ground it moves at cos(slope) of its speed."""
    car = GT.replace(drag_coefficient=0.0, downforce_coefficient=0.0)
    p, *_ = model.car_arrays(car)
    th, ph = math.radians(6.0), math.radians(-12.0)
    out = np.empty(6)
    v = 30.0
    model._derivs(v, 0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 0.0, car.mu, True, p,
                  _road(th, ph, heading=0.7), out)
    assert out[3] == pytest.approx(-G * math.sin(th), rel=1e-12)
    assert out[4] == pytest.approx(-G * math.cos(th) * math.sin(ph), rel=1e-12)
    assert math.hypot(out[0], out[1]) == pytest.approx(v * math.cos(th), rel=1e-12)
    assert math.atan2(out[1], out[0]) == pytest.approx(0.7, abs=1e-12)
    fzf, fzr = model.weighed_axle_loads(v * v, 0.0, p, G * math.cos(th) * math.cos(ph))
    assert fzf + fzr == pytest.approx(p[model.M] * G * math.cos(th) * math.cos(ph), rel=1e-12)
    # a car turned 90 degrees to the track feels the slope across it and the banking along
    model._derivs(v, 0.0, 0.0, 0.7 + math.pi / 2, 0.0, 0.0, 0.0, 0.0, car.mu, True, p,
                  _road(th, ph, heading=0.7), out)
    assert out[3] == pytest.approx(-G * math.cos(th) * math.sin(ph), rel=1e-9)
    assert out[4] == pytest.approx(G * math.sin(th), rel=1e-9)


def test_a_flat_road_is_the_flat_equations():
    """A level road (slope, banking and crest 0) gives the flat derivatives."""
    p, *_ = model.car_arrays(GT)
    flat, level = np.empty(6), np.empty(6)
    args = (42.0, 0.8, 0.12, 0.3, 0.02, 3000.0, 0.0, 1.5, GT.mu, True, p)
    model._derivs(*args, np.empty(0), flat)
    model._derivs(*args, _road(heading=0.3), level)
    assert level == pytest.approx(flat, rel=1e-12, abs=1e-12)


def test_the_tracking_driver_on_a_banked_oval():
    """On a circle banked 0.25 rad with its outer edge up the tracking driver learns to lap
    within 2 % of the 3-D estimate, clean, and well faster than on the same circle flat."""
    n = 300
    xy = circle(150.0, n)
    banked = Track("banked", xy, np.full(n, 8.0), np.full(n, 8.0),
                   banking_rad=np.full(n, -0.25))
    run = drive(banked, GT, laps=6)
    assert run.completed and run.max_off_track_m == 0.0
    best = min(run.lap_times_s)
    assert best == pytest.approx(run.predicted_lap_s, rel=0.02)
    flat = drive(banked.flattened(), GT, laps=3)
    assert best < 0.85 * min(flat.lap_times_s)


def test_the_cars_own_limit_on_a_3d_road_is_the_car_models():
    """The simulated car's quasi-steady limit from its force laws (sim.limit) on a hilly,
    banked oval's mintime line is within 0.5 % of the car model's estimate on the same road,
    as on a flat one; the banking and the hills move both the same way."""
    from test_road import _hilly_oval

    from racingline.laptime import lap_time
    from racingline.optimize import optimize
    from racingline.road import road_of
    from racingline.sim.limit import limit_lap_time_s

    track = _hilly_oval()
    line = optimize(track, GT, model="car").points
    road = road_of(track)
    est = lap_time(line, GT, model="car", road=road).time_s
    limit = limit_lap_time_s(line, GT, road=road)
    assert limit == pytest.approx(est, rel=0.005)
    flat_limit = limit_lap_time_s(line, GT)
    assert flat_limit == pytest.approx(lap_time(line, GT, model="car").time_s, rel=0.005)
    assert limit < 0.97 * flat_limit
