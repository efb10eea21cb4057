"""The lap-time estimate (thesis 2.x, 3.2, 5.3): closed forms, the slow reference model
(tests/reference_laptime.py), the figures of the project's facts (Spa) and invariants of the
speed profile."""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_laptime as ref
from helpers import CARS, car_file, circle, tum_raceline, tum_track
from scipy.integrate import quad
from scipy.optimize import brentq

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.vehicle import RHO, G

MODES = ("flying", "standing", "open")
REAL_TRACKS = ("Spa", "Monza", "Budapest", "Silverstone")


def k_downforce(v: Vehicle) -> float:
    """rho S c_df / (2 m), computed here from the vehicle's fields, not its property."""
    return RHO * v.frontal_area_m2 * v.downforce_coefficient / (2.0 * v.mass_kg)


def k_drag(v: Vehicle) -> float:
    return RHO * v.frontal_area_m2 * v.drag_coefficient / (2.0 * v.mass_kg)


def top_speed(v: Vehicle) -> float:
    """Drag-limited top speed: P / (m v) = k_d v^2."""
    return (v.power_kw * 1000.0 / v.mass_kg / k_drag(v)) ** (1.0 / 3.0)


def grip_limit2(v: Vehicle, curvature: np.ndarray, mu: np.ndarray | float) -> np.ndarray:
    """v_lim^2 from v^2 |kappa| = mu (g + k_df v^2) (3.2), inf where downforce outgrows it."""
    den = np.abs(curvature) - np.asarray(mu) * k_downforce(v)
    with np.errstate(divide="ignore"):
        return np.where(den > 1e-12, np.asarray(mu) * G / np.where(den > 1e-12, den, 1.0),
                        np.inf)


def straight(length_m: float, step_m: float) -> np.ndarray:
    n = int(round(length_m / step_m)) + 1
    return np.column_stack([np.linspace(0.0, length_m, n), np.zeros(n)])


def exact_straight_time(v: Vehicle, length_m: float) -> tuple[float, float]:
    """Exact time and end speed of a straight from rest: a(u) = min(mu (g + k_df u^2),
    P/(m u) - k_d u^2). Grip limits below the crossover speed u*, power and drag above it.
    Grip phase: s = ln(1 + k_df u^2 / g) / (2 mu k_df), t = atan(u sqrt(k_df/g)) / (mu sqrt(g
    k_df)) (the k_df -> 0 limits where there is no downforce); power phase: ds = u^2 du /
    (P/m - k_d u^3) integrates to a log, dt = u du / (P/m - k_d u^3) by quadrature."""
    pm, kd, kdf, mu = v.power_kw * 1000.0 / v.mass_kg, k_drag(v), k_downforce(v), v.mu

    def grip(u):
        return mu * (G + kdf * u * u)

    def drive(u):
        return pm / u - kd * u * u

    vtop = (pm / kd) ** (1.0 / 3.0)
    u_star = brentq(lambda u: drive(u) - grip(u), 1e-9, vtop * (1 - 1e-12), xtol=1e-14)

    def s_grip(u):
        return u * u / (2 * mu * G) if kdf == 0 else math.log1p(kdf * u * u / G) / (2 * mu * kdf)

    def t_grip(u):
        return u / (mu * G) if kdf == 0 else math.atan(u * math.sqrt(kdf / G)) / (
            mu * math.sqrt(G * kdf))

    s0 = s_grip(u_star)
    assert s0 < length_m, "the straight must be long enough to reach the power limit"
    # power phase: pm - kd u^3 = (pm - kd u*^3) exp(-3 kd (s - s0))
    rest = (pm - kd * u_star**3) * math.exp(-3.0 * kd * (length_m - s0))
    v_end = ((pm - rest) / kd) ** (1.0 / 3.0)
    t_pow, err = quad(lambda u: u / (pm - kd * u**3), u_star, v_end, epsabs=1e-12,
                      epsrel=1e-12, limit=200)
    assert err < 1e-9
    return t_grip(u_star) + t_pow, v_end


# ---------------------------------------------------------------- closed forms


@pytest.mark.parametrize("drag", [0.0, 0.32])
def test_circle_without_downforce_is_grip_limited(drag):
    """Circle of R = 100 m: v = sqrt(mu g R) everywhere, lap 2 pi R / sqrt(mu g R) (drag does
    not matter: the power can hold the speed)."""
    radius = 100.0
    car = Vehicle.preset("road").replace(drag_coefficient=drag, downforce_coefficient=0.0)
    lap = lap_time(circle(radius, 2000), car)
    v = math.sqrt(car.mu * G * radius)
    assert lap.time_s == pytest.approx(2 * math.pi * radius / v, rel=2e-6)
    np.testing.assert_allclose(lap.v_mps, v, rtol=1e-9)
    np.testing.assert_allclose(lap.curvature_1pm, 1.0 / radius, rtol=1e-9)  # left turns > 0
    assert lap.length_m == pytest.approx(2 * math.pi * radius, rel=2e-6)


@pytest.mark.parametrize("car_name", ["formula", "gt"])
@pytest.mark.parametrize("radius", [60.0, 100.0])
def test_circle_with_downforce_matches_closed_form(car_name, radius):
    """v^2 / R = mu (g + k_df v^2)  =>  v = sqrt(mu g / (1/R - mu k_df))."""
    car = Vehicle.preset(car_name).replace(drag_coefficient=0.0)
    den = 1.0 / radius - car.mu * k_downforce(car)
    assert den > 0
    v = math.sqrt(car.mu * G / den)
    lap = lap_time(circle(radius, 2000), car)
    assert lap.time_s == pytest.approx(2 * math.pi * radius / v, rel=2e-6)
    np.testing.assert_allclose(lap.v_mps, v, rtol=1e-8)
    # downforce makes the car faster than the no-downforce closed form
    assert lap.time_s < 2 * math.pi * radius / math.sqrt(car.mu * G * radius)


def test_circle_where_downforce_outgrows_curvature_runs_at_top_speed():
    """R = 300 m with the formula car: mu k_df > 1/R, no grip limit anywhere, so the flying
    lap is at the drag-limited top speed all round."""
    radius = 300.0
    car = Vehicle.preset("formula")
    assert 1.0 / radius < car.mu * k_downforce(car)
    lap = lap_time(circle(radius, 2000), car)
    np.testing.assert_allclose(lap.v_mps, top_speed(car), rtol=1e-9)
    assert lap.time_s == pytest.approx(lap.length_m / top_speed(car), rel=1e-9)


def test_flying_lap_never_faster_than_top_speed_on_a_fast_circle():
    """R = 150 m, formula: v_lim = 148 m/s > v_top = 91.9 m/s, so the periodic (flying) profile
    is v_top all round. The passes start at v_lim of the slowest point and only decay towards
    v_top within their two laps, giving speeds of 92-95 m/s and a lap under L / v_top."""
    radius = 150.0
    car = Vehicle.preset("formula")
    lap = lap_time(circle(radius, 2000), car)
    assert lap.v_max_mps <= top_speed(car) * (1 + 1e-9)
    assert lap.time_s >= lap.length_m / top_speed(car) * (1 - 1e-9)


@pytest.mark.parametrize("car_name", CARS)
def test_standing_start_straight_matches_exact_integral(car_name):
    """1000 m from rest, open stage: the explicit passes agree with the exact integral of
    constant power with drag (and the grip cap at low speed) within 0.5 % at 1 m steps (facts:
    ~0.11 % for the road car), and the error shrinks (first order) as the step halves."""
    car = Vehicle.preset(car_name)
    exact_t, exact_v = exact_straight_time(car, 1000.0)
    errors = []
    for step in (2.0, 1.0, 0.5):
        lap = lap_time(straight(1000.0, step), car, mode="open")
        assert lap.v_mps[0] == 0.0
        assert np.all(np.diff(lap.v_mps) > 0)  # accelerating all the way, no braking at the end
        assert lap.v_mps[-1] == pytest.approx(exact_v, rel=5e-3)
        assert lap.length_m == pytest.approx(1000.0, rel=1e-12)
        errors.append(lap.time_s / exact_t - 1.0)
    assert abs(errors[1]) < 5e-3
    assert abs(errors[1]) < 0.6 * abs(errors[0])
    assert abs(errors[2]) < 0.6 * abs(errors[1])


# ---------------------------------------------------------------- the reference model


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("car_name", CARS)
@pytest.mark.parametrize("track_name", REAL_TRACKS)
def test_agrees_with_reference_model(track_name, car_name, mode):
    track = tum_track(track_name)
    car = Vehicle.preset(car_name)
    ref_car = ref.load_car(car_file(car_name))
    lap = lap_time(track.xy, car, mode=mode)
    ref_t, ref_v = ref.lap(track.xy, ref_car, mode=mode)
    assert lap.time_s == pytest.approx(ref_t, rel=1e-9)  # the contract is 0.05 %
    np.testing.assert_allclose(lap.v_mps, ref_v, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lap.curvature_1pm, _curvature(track.xy, mode),
                               rtol=1e-9, atol=1e-12)


def _curvature(xy: np.ndarray, mode: str) -> np.ndarray:
    """The reference's signed curvature, without the end points' on an open stage."""
    k = ref.curvature(xy)
    if mode == "open":
        k[0] = k[-1] = 0.0
    return k


@pytest.mark.parametrize("mode", ["flying", "standing"])
@pytest.mark.parametrize("car_name", CARS)
def test_agrees_with_reference_model_with_mu_scale(car_name, mode):
    track = tum_track("Budapest")
    rng = np.random.default_rng(7)
    mu_scale = rng.uniform(0.6, 1.2, track.n)
    ref_car = ref.load_car(car_file(car_name))
    lap = lap_time(track.xy, Vehicle.preset(car_name), mode=mode, mu_scale=mu_scale)
    ref_t, ref_v = ref.lap(track.xy, ref_car, mu_scale=mu_scale, mode=mode)
    assert lap.time_s == pytest.approx(ref_t, rel=1e-9)
    np.testing.assert_allclose(lap.v_mps, ref_v, rtol=1e-9, atol=1e-9)


#: the benchmark cars' eight figures (the project's bench/cars, the thesis's keys), which the
#: presets are and the facts' lap times below were measured with
BENCH_CARS = {
    "formula": (1.8, 728.0, 1.6, 700.0, 1.5, 1.0, 3.0),
    "gt": (2.0, 1300.0, 1.4, 400.0, 2.0, 0.4, 0.6),
    "road": (1.852, 1500.0, 1.0, 150.0, 2.2, 0.32, 0.0),
}


@pytest.mark.parametrize("car_name", CARS)
def test_the_presets_are_the_benchmark_cars(car_name):
    car = Vehicle.preset(car_name)
    assert (car.width_m, car.mass_kg, car.mu, car.power_kw, car.frontal_area_m2,
            car.drag_coefficient, car.downforce_coefficient) == BENCH_CARS[car_name]


@pytest.mark.parametrize("car_name, centre, raceline", [
    ("formula", 120.24, 105.26), ("gt", 158.00, 140.18), ("road", 205.02, 182.85)])
def test_spa_figures_of_facts(car_name, centre, raceline):
    """The facts' Spa (1401 points): its centre line and the database's racing line."""
    track = tum_track("Spa")
    assert track.n == 1401
    car = Vehicle.preset(car_name)
    assert lap_time(track.xy, car).time_s == pytest.approx(centre, abs=0.005)
    line = tum_raceline("Spa")
    assert lap_time(line[:, :2], car).time_s == pytest.approx(raceline, abs=0.005)


# ---------------------------------------------------------------- invariants


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("car_name", CARS)
@pytest.mark.parametrize("track_name", ["club", "Spa", "Monza"])
def test_speed_never_exceeds_grip_limit_or_top_speed(track_name, car_name, mode):
    track = builtin_track(track_name) if track_name == "club" else tum_track(track_name)
    car = Vehicle.preset(car_name)
    lap = lap_time(track.xy, car, mode=mode)
    # an independent curvature: the circle through each point and its neighbours (5.7)
    p = track.xy
    a, b = p - np.roll(p, 1, axis=0), np.roll(p, -1, axis=0) - p
    c = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
    k = 2 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) / (
        np.hypot(*a.T) * np.hypot(*b.T) * np.hypot(*c.T))
    if mode == "open":
        k[0] = k[-1] = 0.0
    np.testing.assert_allclose(lap.curvature_1pm, k, rtol=1e-9, atol=1e-12)
    vlim2 = grip_limit2(car, k, car.mu)
    assert np.all(lap.v_mps**2 <= vlim2 * (1 + 1e-12))
    assert lap.v_max_mps <= top_speed(car) * (1 + 1e-9)
    assert np.all(lap.v_mps >= 0) and np.isfinite(lap.v_mps).all()
    # the profile touches the grip limit somewhere (it is not just slow everywhere)
    assert np.any(np.isclose(lap.v_mps**2, vlim2, rtol=1e-9))


@pytest.mark.parametrize("car_name", CARS)
@pytest.mark.parametrize("track_name", ["club", "oval", "Budapest", "Spa"])
def test_flying_lap_invariant_under_start_point(track_name, car_name):
    track = builtin_track(track_name) if track_name in ("club", "oval") else tum_track(track_name)
    car = Vehicle.preset(car_name)
    base = lap_time(track.xy, car)
    for shift in (1, 17, track.n // 3, track.n // 2, track.n - 1):
        lap = lap_time(np.roll(track.xy, shift, axis=0), car)
        assert lap.time_s == pytest.approx(base.time_s, rel=1e-9)
        np.testing.assert_allclose(lap.v_mps, np.roll(base.v_mps, shift), rtol=1e-9)
        assert lap.length_m == pytest.approx(base.length_m, rel=1e-12)


@pytest.mark.parametrize("car_name", CARS)
@pytest.mark.parametrize("track_name", ["club", "Monza", "Silverstone"])
def test_standing_start_slower_than_flying(track_name, car_name):
    track = builtin_track(track_name) if track_name == "club" else tum_track(track_name)
    car = Vehicle.preset(car_name)
    flying = lap_time(track.xy, car)
    standing = lap_time(track.xy, car, standing_start=True)
    also = lap_time(track.xy, car, mode="standing")
    assert standing.mode == also.mode == "standing" and flying.mode == "flying"
    assert standing.time_s == also.time_s
    assert standing.time_s > flying.time_s + 0.5  # starting from rest costs real time
    assert standing.v_mps[0] == 0.0 and flying.v_mps[0] > 0.0
    # a standing lap is never faster than the flying profile at any point
    assert np.all(standing.v_mps <= flying.v_mps * (1 + 1e-12))
    assert standing.length_m == pytest.approx(flying.length_m, rel=1e-12)
    # the open stage through the same points stops one segment short and has no end constraint
    open_ = lap_time(track.xy, car, mode="open")
    assert open_.length_m < standing.length_m
    assert open_.time_s <= standing.t_s[-1] * (1 + 1e-12)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("car_name", CARS)
def test_time_is_the_sum_of_segment_times(car_name, mode):
    """t = sum 2 d_i / (v_i + v_{i+1}) (5.5, 5.6); s_m, t_s and length_m are consistent."""
    track = builtin_track("club")
    car = Vehicle.preset(car_name)
    lap = lap_time(track.xy, car, mode=mode)
    p = track.xy
    d = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
    v = lap.v_mps
    seg = 2 * d[:-1] / (v[:-1] + v[1:])  # the n - 1 segments every mode drives
    np.testing.assert_allclose(np.diff(lap.t_s), seg, rtol=1e-12)
    np.testing.assert_allclose(np.diff(lap.s_m), d[:-1], rtol=1e-12)
    assert lap.s_m[0] == 0.0 and lap.t_s[0] == 0.0
    if mode == "flying":
        total = seg.sum() + 2 * d[-1] / (v[-1] + v[0])
        assert lap.length_m == pytest.approx(d.sum(), rel=1e-12)
    elif mode == "standing":  # the closing segment ends at point 0 at an unreported speed
        last = lap.time_s - lap.t_s[-1]  # 2 d / (v_{n-1} + v_end), 0 <= v_end <= v_top
        assert 2 * d[-1] / (v[-1] + top_speed(car)) <= last <= 2 * d[-1] / v[-1]
        total = seg.sum() + last
        assert lap.length_m == pytest.approx(d.sum(), rel=1e-12)
    else:
        total = seg.sum()
        assert lap.t_s[-1] == pytest.approx(lap.time_s, rel=1e-12)
        assert lap.length_m == pytest.approx(d[:-1].sum(), rel=1e-12)
    assert lap.time_s == pytest.approx(total, rel=1e-12)


@pytest.mark.parametrize("car_name", CARS)
@pytest.mark.parametrize("mode", ["flying", "standing"])
def test_mu_scale(car_name, mode):
    track = builtin_track("club")
    car = Vehicle.preset(car_name)
    base = lap_time(track.xy, car, mode=mode)
    ones = lap_time(track.xy, car, mode=mode, mu_scale=np.ones(track.n))
    assert ones.time_s == base.time_s
    np.testing.assert_array_equal(ones.v_mps, base.v_mps)
    # a uniform scale is a car with that mu
    scaled = lap_time(track.xy, car, mode=mode, mu_scale=np.full(track.n, 0.8))
    assert scaled.time_s == pytest.approx(lap_time(track.xy, car.replace(mu=car.mu * 0.8),
                                                   mode=mode).time_s, rel=1e-12)
    # a wet quarter of the track is slower, and never faster anywhere
    wet = np.ones(track.n)
    wet[track.n // 2: 3 * track.n // 4] = 0.7
    slow = lap_time(track.xy, car, mode=mode, mu_scale=wet)
    assert slow.time_s > base.time_s * 1.001
    assert np.all(slow.v_mps <= base.v_mps * (1 + 1e-12))
    # and more grip somewhere is never slower
    grippy = lap_time(track.xy, car, mode=mode, mu_scale=2.0 - wet)
    assert grippy.time_s < base.time_s


def test_lap_result_fields():
    track = builtin_track("oval")
    lap = lap_time(track.xy, Vehicle.preset("gt"))
    n = track.n
    for arr in (lap.v_mps, lap.curvature_1pm, lap.s_m, lap.t_s):
        assert arr.shape == (n,)
    assert lap.v_max_mps == lap.v_mps.max() and lap.v_min_mps == lap.v_mps.min()
    assert lap.length_m == pytest.approx(800 + 2 * math.pi * 80, rel=1e-3)
    assert np.all(np.diff(lap.s_m) > 0) and np.all(np.diff(lap.t_s) > 0)


@pytest.mark.parametrize("points, message", [
    (np.zeros((5, 3)), "(n, 2)"),
    (np.array([[0.0, 0.0], [1.0, 0.0]]), "at least 3"),
    (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), "coincide"),
    (np.array([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]]), "not finite"),
])
def test_bad_points_raise_input_error(points, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        lap_time(points, Vehicle.preset("gt"))


def test_bad_mode_and_mu_scale_raise_input_error():
    p = circle(50.0, 100)
    car = Vehicle.preset("gt")
    with pytest.raises(InputError, match="unknown lap mode"):
        lap_time(p, car, mode="qualifying")
    with pytest.raises(InputError, match="mu_scale"):
        lap_time(p, car, mu_scale=np.ones(99))
    with pytest.raises(InputError, match="mu_scale"):
        lap_time(p, car, mu_scale=np.r_[np.ones(99), 0.0])


def test_low_grip_sector_lowers_speed_only_there_and_near_it():
    """A wet patch (mu_scale 0.6 on 300 m of club) slows the car in it and in the braking and
    acceleration zones around it; elsewhere the flying-lap profile is exactly the dry one."""
    from racingline.circuits import builtin_track

    track = builtin_track("club")
    car = Vehicle.preset("gt")
    scale = np.ones(track.n)
    sector = (track.s_m > 1200) & (track.s_m < 1500)
    scale[sector] = 0.6
    dry = lap_time(track.xy, car)
    wet = lap_time(track.xy, car, mu_scale=scale)
    assert np.all(wet.v_mps <= dry.v_mps + 1e-12)
    assert np.mean(wet.v_mps[sector] < dry.v_mps[sector]) > 0.9  # (not where it enters at a
    # speed the wet grip still allows)
    changed = np.flatnonzero(wet.v_mps != dry.v_mps)
    # one contiguous window from the braking zone before the sector to the acceleration after
    # it, and the rest of the lap exactly as dry
    first, last = np.flatnonzero(sector)[[0, -1]]
    assert np.all(np.diff(changed) == 1)
    assert first - 60 <= changed[0] <= first + 2 and last <= changed[-1] <= last + 60
    assert len(changed) < 0.5 * track.n
    assert wet.time_s > dry.time_s
