"""The road's heights in the speed profile (torcs/elevation.py): analytic curvature, the load a
crest takes and a dip adds, the caps, and a drivable profile."""

import math

import numpy as np
import pytest

from racingline.laptime import lap_time
from racingline.torcs.elevation import (
    CAP_HOLD_M,
    GRIP_SMOOTH_M,
    centre_heights,
    crest_caps,
    line_heights,
    road_profile,
    road_slope,
    vertical_curvature,
)
from racingline.track import Track
from racingline.vehicle import G, Vehicle

CAR = Vehicle("test", 1.9, 1200.0, 1.5, 300.0, 2.0, 0.8, 1.5)


def _loop(n: int = 1200, radius_m: float = 300.0) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([radius_m * np.cos(a), radius_m * np.sin(a)])


def test_vertical_curvature_of_a_sine_road():
    """z = A sin(2 pi s / L) has z'' = -A (2 pi / L)^2 sin(...): the crest's curvature."""
    length, amp = 1000.0, 2.0
    s = np.linspace(0.0, length, 1000, endpoint=False)
    w = 2.0 * math.pi / 100.0  # ten bumps around the loop
    z = amp * np.sin(w * s)
    kz = vertical_curvature(s, z, length, smooth_m=0.5)
    exact = -amp * w * w * np.sin(w * s) / (1.0 + (amp * w * np.cos(w * s)) ** 2) ** 1.5
    assert np.max(np.abs(kz - exact)) < 0.02 * np.max(np.abs(exact))


def test_line_heights_across_a_cambered_road():
    """TORCS's road is flat across between its edges: a line's height is the edges' heights
    interpolated at its offset (right edge at -width_right, left at +width_left), whatever
    the widths on either side; one height per vertex is the road level across."""
    n = 400
    centre = _loop(n, 200.0)
    right, left = np.full(n, 4.0), np.linspace(6.0, 3.0, n)
    track = Track("ring", centre, right, left)
    s = track.s_m
    edges = np.column_stack([np.sin(s / 90.0), 2.0 + np.cos(s / 70.0)])  # z_right, z_left
    offsets = np.linspace(-4.0, 3.0, n) * np.sin(s / 50.0) ** 2
    got = line_heights(track, track.points(offsets), edges)
    share = (offsets + right) / (right + left)
    assert np.allclose(got, edges[:, 0] + share * (edges[:, 1] - edges[:, 0]), atol=1e-9)
    assert np.allclose(line_heights(track, track.points(-right), edges), edges[:, 0])
    assert np.allclose(line_heights(track, track.points(left), edges), edges[:, 1])
    assert np.allclose(centre_heights(edges), edges.mean(axis=1))
    level = edges[:, 1]
    assert np.array_equal(line_heights(track, track.points(offsets), level), level)


def test_a_sharp_crests_cap_is_held_around_it(monkeypatch):
    """A crest's cap holds the speed over CAP_HOLD_M before and after it (a car hopping from
    one of a row of kinks to the next should not brake and accelerate between them), and a
    profile without the hold is only capped at the crest itself."""
    import racingline.torcs.elevation as E

    pts = _loop(2400, 600.0)  # 1.57 m apart
    d = np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(d[:-1])])
    s0 = s[-1] / 2.0
    z = 0.3 * np.exp(-0.5 * ((s - s0) / 3.0) ** 2)  # a short sharp hump
    top = int(np.argmin(np.abs(s - s0)))
    assert CAP_HOLD_M > 0.0
    held, _ = road_profile(pts, z, CAR)
    near = np.abs(s - s0) <= CAP_HOLD_M - d.max()
    assert np.all(held[near] <= held[top] + 1e-9)
    far = np.abs(s - s0) > CAP_HOLD_M + 20.0
    assert held[far].max() > held[top] + 5.0
    monkeypatch.setattr(E, "CAP_HOLD_M", 0.0)
    point, _ = road_profile(pts, z, CAR)
    assert point[top] == pytest.approx(held[top], rel=1e-6)  # the same cap at the crest
    assert point[top - 5] > held[top - 5] + 0.5  # ahead of it the car still runs faster
    assert np.all(point >= held - 1e-9)


def test_caps_on_crest_and_dip():
    caps = crest_caps(np.array([-0.01, 0.0, 0.02, -0.002]), 0.004, share=0.8, dip_share=0.5)
    # on the crest the downforce (0.004 v^2) holds back part of the lift (0.01 v^2)
    assert caps[0] == pytest.approx(math.sqrt(0.8 * G / (0.01 - 0.004)))
    assert math.isinf(caps[1])
    assert caps[2] == pytest.approx(math.sqrt(0.5 * G / (0.02 - 0.004)))
    assert math.isinf(caps[3])  # a gentle crest the downforce outweighs


def test_flat_road_keeps_the_profile():
    pts = _loop()
    est = lap_time(pts, CAR)
    v, t = road_profile(pts, np.zeros(len(pts)), CAR)
    assert np.allclose(v, est.v_mps, rtol=1e-12)
    assert t == pytest.approx(est.time_s, rel=1e-9)


def test_a_crest_caps_the_speed_within_the_cars_limits():
    pts = _loop(2500, 2000.0)  # a loop at the drag-limited top speed, grip to spare
    est = lap_time(pts, CAR)
    d = np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(d[:-1])])
    # one smooth crest a third of the way round, z''(s0) = -3.6 / 30^2 = -1/250 at its top
    s0, width = s[-1] / 3.0, 30.0
    z = 3.6 * np.exp(-0.5 * ((s - s0) / width) ** 2)
    v, t = road_profile(pts, z, CAR, share=0.8)
    top = int(np.argmin(np.abs(s - s0)))
    assert v[top] <= math.sqrt(0.8 * G / (1.0 / 250.0 - CAR.k_downforce)) * 1.01
    assert v[top] < est.v_mps[top] - 5.0  # the cap bites on this fast loop
    assert np.all(v <= est.v_mps + 1e-9)
    assert t > est.time_s
    # every step within the point mass's braking and driving limits (2.16, 2.17) on the
    # road: along the path (1 / cos(slope) longer), gravity along it helping or not
    theta = np.arctan(road_slope(s, z, float(d.sum())))
    dv2 = np.roll(v, -1) ** 2 - v ** 2
    a = dv2 / (2.0 * d / np.cos(theta))
    # (braking into point j with the load the road's curvature there adds, 2.17)
    kz = np.roll(vertical_curvature(s, z, float(d.sum()), GRIP_SMOOTH_M), -1)
    vj, tj = np.roll(v, -1), np.roll(theta, -1)
    grip = CAR.mu * (G * np.cos(tj) + (CAR.k_downforce + kz) * vj ** 2)
    assert np.all(a >= -(grip + CAR.k_drag * vj ** 2 + G * np.sin(tj)) - 1e-6)
    assert np.all(a < CAR.power_per_mass / v - G * np.sin(theta) + 1e-6)
    # far from the crest the profile is the estimate's
    far = np.abs(((s - s0 + s[-1] / 2) % s[-1]) - s[-1] / 2) > 3000.0
    assert np.max(np.abs(v[far] - est.v_mps[far])) < 0.05


def test_a_corner_on_a_crest_is_slower_and_in_a_dip_faster():
    """A circle whose heights rise and fall twice: at a crest's top the load per unit mass is
    g + (k_df + kappa_z) v^2, so the corner's speed is sqrt(mu g / (1/R - mu (k_df +
    kappa_z))) (2.15 with the road's curvature), below the flat circle's; at a dip's bottom
    it is above the flat circle's (short of that formula: the grip left to speed up from the
    crest is small)."""
    radius = 150.0
    pts = _loop(1500, radius)
    n = len(pts)
    d = np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(d[:-1])])
    length = float(d.sum())
    amp, w = 1.5, 2.0 * 2.0 * math.pi / length
    z = amp * np.cos(w * s)  # crests at s = 0 and L/2, dips between
    flat = lap_time(pts, CAR)
    v, t = road_profile(pts, z, CAR, caps=False)
    k = 1.0 / radius
    # the load's curvature is the heights' after the Gaussian smoothing, which scales a wave
    # of wavenumber w by exp(-(sigma w)^2 / 2)
    kz = -amp * w * w * math.exp(-0.5 * (GRIP_SMOOTH_M * w) ** 2)
    assert v[0] == pytest.approx(math.sqrt(CAR.mu * G / (k - CAR.mu * (CAR.k_downforce + kz))),
                                 rel=2e-3)
    assert v[0] < flat.v_mps[0] - 2.0
    assert v[n // 4] > flat.v_mps[n // 4] + 1.0
    assert t > flat.time_s


def test_road_slope_of_a_sine_hill():
    length = 1200.0
    s = np.linspace(0.0, length, 600, endpoint=False)
    w = 2.0 * math.pi * 3.0 / length
    got = road_slope(s, 4.0 * np.sin(w * s), length)
    assert np.max(np.abs(got - 4.0 * w * np.cos(w * s))) < 0.01 * 4.0 * w


def test_the_banking_in_the_profile_is_the_core_roads():
    """A banked circle (outer edge up, as TORCS's ovals): road_profile with the banking gives
    the core's 3-D cornering speed, v^2 = g (sin phi + mu cos phi) / (kappa (cos phi - mu sin
    phi)) for a car without downforce, above the flat road's mu g / kappa; a climb slows a
    line as the core's gravity along the path does (lap_time on the same road)."""
    from racingline.road import Road

    pts = _loop(600, 150.0)
    car = CAR.replace(downforce_coefficient=0.0, power_kw=5000.0)
    bank = np.full(len(pts), -0.25)  # the loop turns left: its outer (right) edge up
    v_flat, _ = road_profile(pts, np.zeros(len(pts)), car, caps=False)
    v_bank, t_bank = road_profile(pts, np.zeros(len(pts)), car, caps=False, banking_rad=bank)
    phi, mu, kappa = 0.25, car.mu, 1.0 / 150.0
    exact = math.sqrt(G * (math.sin(phi) + mu * math.cos(phi))
                      / (kappa * (math.cos(phi) - mu * math.sin(phi))))
    assert np.median(v_flat) == pytest.approx(math.sqrt(mu * G / kappa), rel=2e-3)
    assert np.median(v_bank) == pytest.approx(exact, rel=2e-3)
    core = lap_time(pts, car, road=Road(np.zeros(len(pts)), bank, np.zeros(len(pts))))
    assert t_bank == pytest.approx(core.time_s, rel=1e-9)


def test_a_torcs_plan_is_planned_on_the_banked_road():
    """`plan.plan_line` on a banked oval (TORCS's a 3-D track): the line is mintime's on the
    road and its speeds the road's, so its estimate is below the same oval's flat plan, with
    and without the heights' profile."""
    from racingline.torcs.plan import plan_line

    n = 240
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    xy = np.column_stack([260.0 * np.cos(a), 160.0 * np.sin(a)])
    banked = Track("banked", xy, np.full(n, 8.0), np.full(n, 8.0), z_m=np.zeros(n),
                   banking_rad=np.full(n, -0.2))
    z = np.zeros(n)
    for profile in ("flat", "road"):
        on_road = plan_line(banked, CAR, 1.0, z_m=z, profile=profile)
        flat = plan_line(banked.flattened(), CAR, 1.0, z_m=z, profile=profile)
        assert on_road.estimate_s < 0.97 * flat.estimate_s
