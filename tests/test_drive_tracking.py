"""The tracking driver follows the curve its line describes and brakes as the plan asks
(sim/driver.py): the vertex headings are the tangents of the curve through the vertices (not
the chord between the neighbours, which is off where the segments differ in length), its
lateral error is taken from that curve (not from the chords, which cut inside it), and its
brake pedal makes up, at the front, what the ABS holds back at the rear."""

from __future__ import annotations

import numpy as np
import pytest

from racingline import Vehicle
from racingline.circuits import builtin_track
from racingline.laptime import lap_time
from racingline.sim import drive, margin_line
from racingline.sim.driver import line_plan
from racingline.track import Track

RADIUS = 40.0


def _circle(n: int, jitter: float) -> np.ndarray:
    """n points counter-clockwise on a circle of RADIUS, each moved along it by up to `jitter`
    of the mean spacing (seeded)."""
    rng = np.random.default_rng(1)
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    th = th + rng.uniform(-jitter, jitter, n) * (2.0 * np.pi / n)
    return np.c_[RADIUS * np.cos(th), RADIUS * np.sin(th)]


def test_line_plan_headings_are_the_tangents_where_the_spacing_is_uneven():
    xy = _circle(40, 0.3)
    heading = line_plan(xy, np.ones(len(xy)))[5]
    tangent = np.arctan2(xy[:, 1], xy[:, 0]) + 0.5 * np.pi
    err = (heading - tangent + np.pi) % (2.0 * np.pi) - np.pi
    # the chord from the vertex before to the one after was up to kappa |d_out - d_in| / 2 off
    # (0.02 rad here, 0.03 rad on Norisring's drive line)
    assert np.abs(err).max() < 1e-3


@pytest.mark.parametrize("jitter", [0.0, 0.3])
@pytest.mark.parametrize("name", ["formula", "gt", "road"])
def test_the_car_drives_the_arc_through_a_coarse_line(name, jitter):
    """A circle drawn with 40 vertices (6.3 m chords, each 0.12 m inside the arc at its
    middle), evenly or unevenly spaced: the car goes round on the arc. Before, it followed the
    chords, 6-9 cm inside, and with uneven spacing the headings' errors swung it up to 0.9 m
    off the circle."""
    xy = _circle(40, jitter)
    half = np.full(len(xy), 6.0)
    track = Track("circle", xy, half, half.copy())
    r = drive(track, Vehicle.preset(name), xy, laps=3, driver_params={"learn_step": 0.0})
    assert r.completed and r.max_off_track_m == 0.0
    tele = r.telemetry
    last = tele["lap"] == 2
    radial = np.hypot(tele["x_m"][last], tele["y_m"][last]) - RADIUS
    assert np.abs(radial).max() < 0.03


@pytest.mark.parametrize("name", ["gt", "road"])
def test_the_car_brakes_as_the_plan_asks_while_cornering(name):
    """At 0.97 of its grip on club the rear's ABS holds its brakes back at the turns' entries
    (its friction ellipse is mostly cornering force); the pedal goes further so that the front
    gives the rest, as the car model's braking limit assumes. With the pedal the wanted force
    over the brakes' force the car braked short of the plan there and arrived too fast: the
    gt by 2.4 m/s (10 m off the track), the road car by 3.6 m/s (2.8 with the chords'
    driver before)."""
    track = builtin_track("club")
    car = Vehicle.preset(name)
    line = margin_line(track, car, model="car")
    grip = 0.97
    r = drive(track, car, line, laps=2, driver_params={"learn_step": 0.0, "plan_grip": grip})
    assert r.completed and r.max_off_track_m == 0.0
    aim = lap_time(line, car.replace(mu=car.mu * grip), model="car").v_mps[:len(line)]
    sl = line_plan(line, aim)[1]
    tele = r.telemetry
    lap = (tele["lap"] == 1) & (tele["brake"] > 0.0)
    over = tele["v_mps"][lap] - np.interp(tele["s_m"][lap], sl, np.r_[aim, aim[0]])
    assert over.max() < 1.0


@pytest.mark.parametrize("name", ["formula", "gt", "road"])
def test_the_car_holds_the_plans_speed_in_a_steady_turn(name):
    """Round a circle the plan's speed is constant; the tyres' side forces, across wheels that
    run at a slip angle, drag the car back by |F_y| sin a, which the car model charges and the
    driver's drive now gives. Before, the car ran 0.13-0.17 m/s under the plan (the speed
    feedback's error that the missing force leaves), as on every corner of every track."""
    xy = _circle(40, 0.0)
    half = np.full(len(xy), 6.0)
    track = Track("circle", xy, half, half.copy())
    car = Vehicle.preset(name)
    r = drive(track, car, xy, laps=3, driver_params={"learn_step": 0.0})
    grip = r.lap_grip[0]
    aim = lap_time(xy, car.replace(mu=car.mu * grip), model="car").v_mps[:len(xy)]
    tele = r.telemetry
    assert abs(tele["v_mps"][tele["lap"] == 2].mean() - aim.mean()) < 0.03


@pytest.mark.parametrize("radius", [40.0, 150.0])
def test_a_tyre_with_curvature_factor_is_tracked_without_offset(radius):
    """The AV21's tyres have a Magic Formula curvature factor E = -1.41: the driver's steady
    sideslip must come from that curve. With E = 0 its rear slip angle came out 0.03 rad too
    large, which the heading feedback (x_la 23.5 m) held as 0.32-0.33 m inside the line in
    any steady turn, and 0.8 m inside at Mount Panorama's hairpin (off the track there)."""
    n = int(2.0 * np.pi * radius / 3.0)
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    xy = np.c_[radius * np.cos(th), radius * np.sin(th)]
    half = np.full(n, 6.0)
    track = Track("circle", xy, half, half.copy())
    r = drive(track, Vehicle.preset("av21"), xy, laps=2, driver_params={"learn_step": 0.0})
    assert r.completed
    tele = r.telemetry
    assert np.abs(tele["lateral_error_m"][tele["lap"] == 1]).max() < 0.05


def test_the_learning_gt_stays_on_club():
    """The gt learning club for 8 laps stays on the track: where the rear is at its limit
    and the car too fast the driver coasts, the tyres' drag slowing it, rather than drive to
    hold the speed against that drag (which kept it 1.3 m/s over the plan at s = 2000 m and
    slid it 16 m wide on its fourth lap)."""
    track = builtin_track("club")
    car = Vehicle.preset("gt")
    r = drive(track, car, margin_line(track, car, model="car"), laps=8)
    assert r.completed and r.max_off_track_m == 0.0 and r.max_lateral_error_m < 1.0
