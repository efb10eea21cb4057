"""The tracking driver's lap-by-lap learning (sim/driver.py learned_grip, sim/drive.py): it
plans its first lap as before, then more of the grip where its laps stay clean and less where
the car slides; it gets faster, stays on the track, and does the same every time."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from racingline import InputError, Vehicle
from racingline.circuits import builtin_track
from racingline.cli import main
from racingline.sim import drive, margin_line
from racingline.sim.driver import (
    STAT_BRAKE_OVER,
    STAT_ERR,
    STAT_ROOM,
    STAT_SLIP_R,
    TRACKING_PARAMS,
    lap_stats,
    learned_grip,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def hatch_on_club():
    """The README's drive example: examples/hatch.toml (front drive, a high centre of
    gravity: a uniform 0.97 of its grip lost the line here) on club, on drive's own line."""
    track = builtin_track("club")
    car = Vehicle.load(ROOT / "examples" / "hatch.toml")
    return track, car, margin_line(track, car, model="car")


def test_the_learned_laps_are_faster_and_stay_on_the_track(hatch_on_club):
    track, car, line = hatch_on_club
    learned = drive(track, car, line, laps=7)
    fixed = drive(track, car, line, laps=7, driver_params={"learn_step": 0.0})
    assert learned.completed and learned.max_off_track_m == 0.0
    # learning never makes the tracking worse than the driver's without it: every lap within
    # 1 m of the line, the last ones within learn_hold_m of the first's error (the driver that
    # followed the chords with the chords' headings slid 7.5 m wide near s = 815 m here at
    # 0.95 of the grip; following the curve, 0.42 m on every lap; a slide is still trouble on
    # any lap: test_learned_grip_rises_where_clean_and_falls_where_the_car_slid)
    assert learned.max_lateral_error_m < fixed.max_lateral_error_m + 0.5
    tele = learned.telemetry
    err = [np.abs(tele["lateral_error_m"][tele["lap"] == k]).max() for k in range(7)]
    assert max(err) < 1.0
    assert max(err[-2:]) < err[0] + TRACKING_PARAMS["learn_hold_m"]
    # the first lap is the driver's without learning, to the bit
    assert learned.lap_times_s[0] == fixed.lap_times_s[0]
    assert learned.lap_plan_s[0] == fixed.lap_plan_s[0]
    # then it plans with more of the grip, and drives faster, by more than 0.8 %
    assert learned.lap_grip[0] == TRACKING_PARAMS["plan_grip"]
    assert learned.lap_grip[-1] > learned.lap_grip[0] + 0.02
    assert all(np.diff(learned.lap_plan_s[:5]) < 0.0)
    assert learned.best_lap_s < 0.992 * learned.lap_times_s[0]
    assert learned.best_lap_s < 0.992 * min(fixed.lap_times_s)
    # without learning every lap aims at the same plan
    assert set(fixed.lap_plan_s) == {fixed.lap_plan_s[0]}
    assert set(fixed.lap_grip) == {TRACKING_PARAMS["plan_grip"]}


def test_the_learning_is_deterministic(hatch_on_club):
    track, car, line = hatch_on_club
    a = drive(track, car, line, laps=4)
    b = drive(track, car, line, laps=4)
    assert a.lap_times_s == b.lap_times_s and a.lap_plan_s == b.lap_plan_s
    np.testing.assert_array_equal(a.grip_fraction, b.grip_fraction)
    np.testing.assert_array_equal(a.telemetry["v_mps"], b.telemetry["v_mps"])


def _line(n: int = 200, radius: float = 100.0):
    """A circle's arc lengths, a speed of 30 m/s (what learned_grip reads of the line) and a
    clean first lap's evidence: 0.2 m from the line, 0.5 m from the edges, the rear tyres at
    90 % of their peak."""
    step = 2.0 * np.pi * radius / n
    first = lap_stats(n)
    first[:, STAT_ERR] = 0.2
    first[:, STAT_ROOM] = 0.5
    first[:, STAT_SLIP_R] = 0.9
    return np.arange(n + 1) * step, np.full(n, 30.0), first


def _learn(lap: np.ndarray, first: np.ndarray, sl: np.ndarray, v: np.ndarray,
           grip: float = 0.97) -> tuple[np.ndarray, np.ndarray]:
    """`learned_grip` of one lap's evidence from a uniform grip and the highest ceiling."""
    n = v.shape[0]
    return learned_grip(np.full(n, grip), np.full(n, TRACKING_PARAMS["learn_max"]), lap, first,
                        sl, v, dict(TRACKING_PARAMS))


def test_learned_grip_rises_where_clean_and_falls_where_the_car_slid():
    prm = dict(TRACKING_PARAMS)
    sl, v, first = _line()
    n = v.shape[0]
    grip = np.full(n, prm["plan_grip"])
    cap = np.full(n, prm["learn_max"])
    up, cap_up = learned_grip(grip, cap, first.copy(), first, sl, v, prm)
    np.testing.assert_allclose(up, prm["plan_grip"] + prm["learn_step"])
    # a slide at vertex 100: 1.5 m off the line
    slid = first.copy()
    slid[100, STAT_ERR] = 1.5
    down, cap_down = learned_grip(up, cap_up, slid, first, sl, v, prm)
    ds = sl[1] - sl[0]
    before = int(round(v[0] * prm["learn_window_s"] / ds))  # the window before the slide
    assert np.all(down[100 - before:101] < prm["plan_grip"])
    assert np.all(cap_down[100 - before:101] < prm["plan_grip"])
    # the ceiling ramps back up, at learn_ramp per metre, and far away the grip still rises
    assert np.all(np.diff(cap_down) <= prm["learn_ramp"] * ds + 1e-12)
    assert down[40] == pytest.approx(up[40] + prm["learn_step"])
    # after the slide, it never rises there again above the level below plan_grip
    again, _ = learned_grip(down, cap_down, first.copy(), first, sl, v, prm)
    assert np.all(again[100 - before:101] <= down[100 - before:101])


def test_learned_grip_holds_where_the_rear_nears_its_peak():
    prm = dict(TRACKING_PARAMS)
    sl, v, first = _line()
    warm = first.copy()
    warm[50, STAT_SLIP_R] = 0.99  # past learn_slip and more than on the first lap
    held, cap = _learn(warm, first, sl, v)
    assert held[50] == 0.97 and cap[50] == 0.97
    assert held[150] == pytest.approx(0.98)
    # where the first lap already took the rear to its peak, the grip never rises
    first[120, STAT_SLIP_R] = 0.998
    start, _ = _learn(first.copy(), first, sl, v, prm["plan_grip"])
    assert start[120] == prm["plan_grip"] and start[20] > prm["plan_grip"]


def test_learned_grip_holds_where_a_full_brake_pedal_falls_behind_the_plan():
    """Where the car ran above the plan's speed with the pedal full down (the ABS finds no
    more braking than that) by more than learn_brake_mps, the grip holds before that point;
    keeping up with the plan there (or above it by less) lets it rise. Raised there, the AV21
    on the flat Mount Panorama slid 6 m wide into the hairpin at 1.75 km."""
    sl, v, first = _line()
    lap = first.copy()
    lap[80, STAT_BRAKE_OVER] = 0.3
    lap[160, STAT_BRAKE_OVER] = 0.05
    grip, cap = _learn(lap, first, sl, v)
    assert grip[80] == 0.97 and cap[80] == 0.97
    assert grip[75] == 0.97  # the braking zone before it holds too
    assert grip[160] == pytest.approx(0.98) and grip[20] == pytest.approx(0.98)
    # a vertex without a full pedal keeps -inf: no evidence
    assert lap_stats(3)[:, STAT_BRAKE_OVER].max() == -np.inf


def test_learned_grip_holds_where_a_close_first_lap_gets_closer():
    """Where the first lap passed 4 cm from an edge, a lap 2 cm nearer (not yet 5 cm, the
    trouble) holds the grip: rising further took Norisring/gt 5 mm beyond the hairpin's edge;
    nearer by as much where the first lap had room lets it rise."""
    sl, v, first = _line()
    first[60, STAT_ROOM] = 0.04
    lap = first.copy()
    lap[60, STAT_ROOM] = 0.02
    lap[150, STAT_ROOM] = 0.48
    grip, cap = _learn(lap, first, sl, v)
    assert grip[60] == 0.97 and cap[60] == 0.97
    assert grip[150] == pytest.approx(0.98)


@pytest.mark.parametrize(("params", "what"), [
    ({"learn_step": -0.01}, "learn_step"), ({"learn_step": 0.2}, "learn_step"),
    ({"learn_max": 0.9}, "learn_max"), ({"learn_window_s": 0.0}, "learn_window_s"),
    ({"learn_ramp": float("nan")}, "learn_ramp")])
def test_bad_learning_parameters_are_named(params, what):
    track = builtin_track("oval")
    with pytest.raises(InputError, match=what):
        drive(track, Vehicle.preset("gt"), track.xy, driver_params=params)


def test_laps_json_has_each_laps_plan(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["drive", "oval", "--car", "gt", "--laps", "3", "--out", str(out),
                 "--no-progress"])
    assert code == 0, capsys.readouterr().err
    laps = json.loads((out / "laps.json").read_text())
    assert laps["completed"] and len(laps["lap_plan_s"]) == len(laps["lap_grip"]) == 3
    assert laps["lap_grip"][0] == TRACKING_PARAMS["plan_grip"] < laps["lap_grip"][2]
    assert laps["lap_plan_s"][2] < laps["lap_plan_s"][0]
    assert laps["best_lap_s"] == min(laps["lap_times_s"]) < laps["lap_times_s"][0]


def test_the_thesis_driver_does_not_learn():
    track = builtin_track("oval")
    car = Vehicle.preset("gt")
    r = drive(track, car, margin_line(track, car, 2.5, model="car"), laps=2, driver="thesis")
    assert r.completed and len(r.lap_plan_s) == 2 and r.lap_plan_s[0] == r.lap_plan_s[1]
    assert r.lap_grip == (r.lap_grip[0],) * 2


def test_a_wide_line_is_a_slide_only_with_a_tyre_past_its_peak():
    """Where the first lap already ran wide (1.3 m: at Norisring's first hairpin the formula
    car's steering is at its lock at 14 m/s), a later lap as wide is no trouble while both
    axles stay below their peak force; with a tyre past it, it is a slide (learn_slide_m:
    trouble on any lap). Before, the lock's 1.26 m on lap 2 counted as a slide and took the
    grip down over the 500 m before the hairpin."""
    prm = dict(TRACKING_PARAMS)
    sl, v, first = _line()
    n = v.shape[0]
    first[100, STAT_ERR] = 1.3
    grip = np.full(n, prm["plan_grip"])
    cap = np.full(n, prm["learn_max"])
    lap = first.copy()
    lap[100, STAT_ERR] = 1.32
    up, _ = learned_grip(grip, cap, lap, first, sl, v, prm)
    assert up[100] > prm["plan_grip"]
    lap[100, STAT_SLIP_R] = 1.02
    down, _ = learned_grip(grip, cap, lap, first, sl, v, prm)
    assert down[100] < prm["plan_grip"]
    # wider than the first lap by learn_err_m is trouble whatever the tyres
    lap[100, STAT_SLIP_R] = 0.9
    lap[100, STAT_ERR] = 1.3 + prm["learn_err_m"] + 0.01
    down, _ = learned_grip(grip, cap, lap, first, sl, v, prm)
    assert down[100] < prm["plan_grip"]
