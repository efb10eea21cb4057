"""Lap-time sensitivities: the passes' adjoint by the vehicle's figures against central
differences of the estimate at a fixed line (flat and 3-D tracks, every lap mode), an analytic
circle, the optimal line's figures against re-optimized mintime lines, and the command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import circle, tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.cli import main
from racingline.optimize import optimize
from racingline.road import road_of
from racingline.sensitivity import (
    CAR_KEYS,
    KEYS,
    STEPS,
    ZERO_OFF,
    car_keys,
    figure,
    line_sensitivity,
    sensitivity,
    vary,
)
from racingline.track import Track
from racingline.vehicle import G


def fixed_line_difference(track: Track, car: Vehicle, offsets: np.ndarray, key: str,
                          mode: str = "flying", rel: float = 1e-4) -> float:
    """d lap time / d key of the line held fixed by central differences (second-order
    one-sided at a figure that is 0, as the road car's downforce)."""
    pts = track.points(offsets)
    road = road_of(track)

    def time_at(value: float) -> float:
        return lap_time(pts, car.replace(**{key: value}), mode=mode, mu_scale=track.mu_scale,
                        road=road).time_s

    x = getattr(car, key)
    if x == 0.0:
        h = 1e-5
        return (-3.0 * time_at(0.0) + 4.0 * time_at(h) - time_at(2.0 * h)) / (2.0 * h)
    h = x * rel
    return (time_at(x + h) - time_at(x - h)) / (2.0 * h)


def stage(club: Track) -> Track:
    return Track("stage", club.xy[:300], club.width_right_m[:300], club.width_left_m[:300],
                 closed=False)


def assert_matches_differences(track, car, offsets, mode="flying"):
    se = line_sensitivity(track, car, offsets, mode=mode)
    assert se.time_s == pytest.approx(lap_time(track.points(offsets), car, mode=mode,
                                               road=road_of(track)).time_s, rel=1e-12)
    assert se.derivative["width_m"] == 0.0  # the line held fixed does not move
    for key in KEYS[1:]:
        fd = fixed_line_difference(track, car, offsets, key, mode)
        assert se.derivative[key] == pytest.approx(fd, rel=5e-5, abs=1e-9), key
        assert se.per_vertex[key].sum() == pytest.approx(se.derivative[key], rel=1e-12)


@pytest.mark.parametrize("name,car", [("club", "gt"), ("oval", "formula"), ("club", "road")])
def test_adjoint_matches_differences_on_the_builtin_tracks(name, car):
    track = builtin_track(name)
    vehicle = Vehicle.preset(car)
    assert_matches_differences(track, vehicle, track.centerline_offsets(vehicle.width_m))


@pytest.mark.parametrize("mode", ["standing", "open"])
def test_adjoint_matches_differences_from_rest(mode):
    club = builtin_track("club")
    track = stage(club) if mode == "open" else club
    car = Vehicle.preset("gt")
    assert_matches_differences(track, car, track.centerline_offsets(car.width_m), mode)


def test_adjoint_matches_differences_on_a_real_track_and_a_banked_one():
    spa = tum_track("Spa")
    road = Vehicle.preset("road")
    assert_matches_differences(spa, road, spa.centerline_offsets(road.width_m))
    lvms = builtin_track("LVMS")
    av21 = Vehicle.preset("av21")
    assert_matches_differences(lvms, av21, lvms.centerline_offsets(av21.width_m))


def ring(radius: float = 100.0, n: int = 2000) -> Track:
    half = np.full(n, 5.0)
    return Track("ring", circle(radius, n), half, half)


def test_circle_at_its_grip_limit_analytic():
    """On a circle of radius R at its limit: T = 2 pi R / sqrt(mu g R) without downforce, so
    dT/dmu = -T / (2 mu) and neither power nor drag nor mass is worth anything; with
    downforce v^2 = u = mu g / (kappa - mu k_df), dT/dmu = -T (1 + u k_df / g) / (2 mu) and
    dT/dk_df = -T u / (2 g)."""
    track = ring()
    car = Vehicle.preset("gt").replace(downforce_coefficient=0.0)
    se = line_sensitivity(track, car, np.zeros(track.n))
    t = se.time_s
    assert t == pytest.approx(2 * math.pi * 100.0 / math.sqrt(car.mu * G * 100.0), rel=1e-5)
    assert se.derivative["mu"] == pytest.approx(-t / (2 * car.mu), rel=1e-9)
    for key in ("power_kw", "drag_coefficient", "mass_kg", "frontal_area_m2"):
        assert abs(se.derivative[key]) < 1e-12, key
    assert se.derivative["downforce_coefficient"] < 0.0  # downforce would help
    car = Vehicle.preset("gt")
    se = line_sensitivity(track, car, np.zeros(track.n))
    t = se.time_s
    u = float(np.mean(lap_time(track.xy, car).v_mps ** 2))
    kdf = car.k_downforce
    assert se.derivative["mu"] == pytest.approx(-t * (1 + u * kdf / G) / (2 * car.mu), rel=1e-9)
    dkdf = -t * u / (2 * G)
    c = 1.2041 * car.frontal_area_m2 / (2 * car.mass_kg)
    assert se.derivative["downforce_coefficient"] == pytest.approx(dkdf * c, rel=1e-9)
    assert se.derivative["mass_kg"] == pytest.approx(dkdf * -kdf / car.mass_kg, rel=1e-9)
    assert abs(se.derivative["power_kw"]) < 1e-12


@pytest.mark.parametrize("name,car", [("club", "gt"), ("oval", "formula")])
def test_optimal_line_agrees_with_reoptimized_lines(name, car):
    """dT*/d key against central differences of re-optimized mintime lines at the natural
    steps (10 kg, 10 kW, 0.01 of mu, 0.1 m of width...): within 2 % where the change is well
    above mintime's noise (its second differences are at most 1e-2 s here)."""
    track = builtin_track(name)
    vehicle = Vehicle.preset(car)
    res = optimize(track, vehicle)
    se = sensitivity(track, vehicle, result=res)
    assert se.status == 0 and se.line == "optimal" and se.time_s == res.time_s
    checked = 0
    for key in KEYS:
        x, h = getattr(vehicle, key), STEPS[key]
        up = optimize(track, vehicle.replace(**{key: x + h})).time_s
        down = optimize(track, vehicle.replace(**{key: x - h})).time_s
        if abs(up - down) < 0.01:
            continue
        checked += 1
        assert se.derivative[key] == pytest.approx((up - down) / (2 * h), rel=0.02), key
    assert checked >= 6
    # the corners' sectors tile the lap: their sums are the lap's
    assert len(se.corners) >= 2
    for key in KEYS:
        assert se.per_corner_s[key].sum() == pytest.approx(se.per_step_s[key], rel=1e-9,
                                                            abs=1e-12)


CAR_CHECKED = ("mass_kg", "mu", "power_kw", "downforce_coefficient", "aero_front_fraction",
               "front_weight_fraction", "shift_time_s", "tyre_c")


def test_car_model_agrees_with_reoptimized_lines():
    """Under the car model (its envelope rebuilt for each step), dT*/d key of the thesis's and
    the [dynamics] keys against central differences of re-optimized car-model mintime lines:
    within 2 % where the change is above 0.03 s (on oval/formula all of these are within
    1 %; a key of 0.003 s, cg_height_m, is within mintime's noise)."""
    track = builtin_track("oval")
    vehicle = Vehicle.preset("formula")
    res = optimize(track, vehicle, model="car")
    se = sensitivity(track, vehicle, result=res, model="car")
    assert se.model == "car" and se.keys == car_keys(vehicle)
    assert [row["key"] for row in se.rows()] == list(se.keys)
    checked = 0
    for key in CAR_CHECKED:
        x, h = figure(vehicle, key), STEPS[key]
        up = optimize(track, vary(vehicle, key, x + h), model="car").time_s
        down = optimize(track, vary(vehicle, key, x - h), model="car").time_s
        if abs(up - down) < 0.03:
            continue
        checked += 1
        assert se.derivative[key] == pytest.approx((up - down) / (2 * h), rel=0.02), key
    assert checked >= 6
    for key in se.keys:  # the per-vertex shares (each step's difference) sum to the figure
        assert se.per_vertex[key].sum() == pytest.approx(se.derivative[key], rel=1e-9,
                                                         abs=1e-15)


def test_car_model_figures_not_in_use():
    """A key whose 0 means "not in use" is left out while 0; with the car's own tyre_mu set
    the vehicle's mu is not read (its derivative exactly 0) and tyre_mu's takes its place;
    with no load sensitivity (the load factors both 1) the lateral transfer cannot change the
    axles' grip, so the track width's and the roll stiffness split's are exactly 0."""
    track = builtin_track("oval")
    car = Vehicle.preset("gt")
    keys = car_keys(car)
    assert set(keys) <= set(CAR_KEYS) and keys[:len(KEYS)] == KEYS
    assert not any(k in keys for k in ZERO_OFF if figure(car, k) == 0.0)
    offsets = np.zeros(track.n)
    se = line_sensitivity(track, car, offsets, model="car")
    assert se.derivative["track_width_m"] == 0.0
    assert se.derivative["roll_stiffness_front_fraction"] == 0.0
    assert se.derivative["mu"] < 0.0
    own = vary(car, "tyre_mu", car.mu)  # the same grip, now the car model's own figure
    se2 = line_sensitivity(track, own, offsets, model="car")
    assert "tyre_mu" in se2.keys and se2.derivative["mu"] == 0.0
    assert se2.derivative["tyre_mu"] == pytest.approx(se.derivative["mu"], rel=1e-9)


def test_bad_requests_are_input_errors():
    track = builtin_track("oval")
    car = Vehicle.preset("gt")
    res = optimize(track, car)
    with pytest.raises(InputError, match="car model's time-optimal line"):
        sensitivity(track, car, result=res, model="car")
    with pytest.raises(InputError, match="front_weight_fraction"):
        vary(car, "front_weight_fraction", 1.5)
    with pytest.raises(InputError, match="unknown figure 'wingspan_m'"):
        vary(car, "wingspan_m", 1.0)
    with pytest.raises(InputError, match="vehicle"):
        sensitivity(track, Vehicle.preset("road"), result=res)
    with pytest.raises(InputError, match="standing"):
        sensitivity(track, car, result=res, mode="standing")
    with pytest.raises(InputError, match="offsets"):
        line_sensitivity(track, car, np.zeros(3))


def test_command_prints_the_table_and_json(capsys):
    assert main(["sensitivity", "oval", "--car", "formula"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    lines = out.splitlines()
    assert lines[0].startswith("oval / formula: optimal flying lap")
    for key in KEYS:
        assert any(line.split()[0] == key for line in lines[2:9]), key
    assert "10 kg" in out and "per corner" in out
    assert main(["sensitivity", "oval", "--car", "formula", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["key"] for p in data["parameters"]] == list(KEYS)
    assert data["lap_time_s"] > 0 and data["corners"]


@pytest.mark.parametrize("argv,fragment", [
    (["sensitivity", "nowhere", "--car", "gt"], "unknown track 'nowhere'"),
    (["sensitivity", "club", "--car", "nocar"], "unknown vehicle 'nocar'"),
])
def test_command_bad_input_is_one_line(capsys, argv, fragment):
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("racingline: error: ") and err.count("\n") == 1
    assert fragment in err
