"""The NLP reference optimizer (direct transcription, IPOPT through CasADi)."""

from __future__ import annotations

import numpy as np
import pytest

from racingline import Vehicle
from racingline.circuits import builtin_track
from racingline.optimize.problem import LineProblem
from racingline.track import Track
from racingline.vehicle import G

pytest.importorskip("casadi")

from racingline.optimize import nlp, optimize  # noqa: E402


def _car(name: str = "road") -> Vehicle:
    return Vehicle.preset(name)


@pytest.fixture(scope="module")
def oval() -> tuple[LineProblem, dict]:
    problem = LineProblem(builtin_track("oval"), _car())
    return problem, nlp.run(problem)


def test_converges_within_bounds(oval: tuple[LineProblem, dict]) -> None:
    problem, res = oval
    assert res["status"] == "Solve_Succeeded"
    lo, hi = problem.bounds
    assert (res["offsets"] >= lo).all() and (res["offsets"] <= hi).all()
    assert res["evaluations"] == res["iterations"] > 0
    assert res["value"] == pytest.approx(problem.evaluate(res["offsets"]), rel=1e-12)
    # the speeds are free in the NLP: its objective is at most slightly optimistic
    assert res["nlp_time_s"] <= res["value"] * (1 + 1e-6)
    assert res["nlp_time_s"] > 0.97 * res["value"]


def test_beats_centre_line_and_linear(oval: tuple[LineProblem, dict]) -> None:
    problem, res = oval
    centre = problem.track.centerline_offsets(problem.vehicle.width_m)
    assert res["value"] < problem.evaluate(centre)
    lin = optimize(problem.track, problem.vehicle, method="linear")
    assert res["value"] <= lin.time_s * 1.005


def test_pins_hold() -> None:
    problem = LineProblem(builtin_track("oval"), _car())
    lo, hi = problem.bounds
    pins = [(0, 0.0), (70, float(lo[70])), (130, float(0.5 * hi[130]))]
    object.__setattr__(problem, "pins", pins)
    res = nlp.run(problem)
    assert res["status"] == "Solve_Succeeded"
    for i, off in pins:
        assert abs(res["offsets"][i] - off) <= 1e-6


def test_open_stage() -> None:
    club = builtin_track("club")
    m = 300
    track = Track("club-open", club.xy[:m], club.width_right_m[:m], club.width_left_m[:m],
                  None, False)
    problem = LineProblem(track, _car(), mode="open")
    res = nlp.run(problem)
    assert res["status"] == "Solve_Succeeded"
    assert res["v_mps"][0] == 0.0
    centre = track.centerline_offsets(problem.vehicle.width_m)
    assert res["value"] < problem.evaluate(centre)


def test_circle_speed_is_grip_limit() -> None:
    n, radius = 200, 100.0
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    xy = radius * np.column_stack([np.cos(ang), np.sin(ang)])
    ring = Track("ring", xy, np.full(n, 5.0), np.full(n, 5.0))
    car = Vehicle(name="plain", width_m=2.0, mass_kg=1000.0, mu=1.1, power_kw=150.0,
                  frontal_area_m2=2.0, drag_coefficient=0.0, downforce_coefficient=0.0)
    problem = LineProblem(ring, car)
    res = nlp.run(problem)
    assert res["status"] == "Solve_Succeeded"
    p = problem.points(res["offsets"])
    r_line = np.hypot(p[:, 0], p[:, 1])
    # the lap takes 2 pi sqrt(R / (mu g)): the inner edge all round is the fastest line
    assert r_line == pytest.approx(radius - 4.0, abs=1e-5)
    assert res["v_mps"] == pytest.approx(np.sqrt(car.mu * G * r_line), rel=1e-6)
    assert res["value"] == pytest.approx(res["nlp_time_s"], rel=1e-6)


def test_standing_start() -> None:
    problem = LineProblem(builtin_track("oval"), _car(), mode="standing")
    res = nlp.run(problem)
    assert res["status"] == "Solve_Succeeded"
    assert res["v_mps"][0] == 0.0
    centre = problem.track.centerline_offsets(problem.vehicle.width_m)
    assert res["value"] < problem.evaluate(centre)
    flying = LineProblem(builtin_track("oval"), _car())
    assert res["value"] > flying.evaluate(res["offsets"])  # a start from rest costs time


def test_nlp_through_optimize_is_honest():
    """Through optimize(): on the track, and its reported time is the passes' time of its line."""
    from racingline import lap_time

    track = builtin_track("oval")
    car = Vehicle.preset("road")
    res = optimize(track, car, method="nlp")
    lo, hi = track.bounds(car.width_m)
    assert np.all(res.offsets >= lo) and np.all(res.offsets <= hi)
    assert res.time_s == lap_time(track.points(res.offsets), car).time_s
    centre = lap_time(track.points(track.centerline_offsets(car.width_m)), car).time_s
    assert res.time_s < centre


def test_downforce_car_converges_on_a_real_track() -> None:
    """The formula car (high downforce) on Norisring from mintime's line: the friction
    circles' norm form reaches Solve_Succeeded (the squared form stopped at the iteration
    limit there), and its line is within 0.5 % of mintime's under the passes."""
    from helpers import tum_track

    problem = LineProblem(tum_track("Norisring"), _car("formula"))
    start = optimize(problem.track, problem.vehicle)
    res = nlp.run(problem, start.offsets)
    assert res["status"] == "Solve_Succeeded"
    assert abs(res["value"] / start.time_s - 1.0) < 5e-3
    lo, hi = problem.bounds
    assert (res["offsets"] >= lo).all() and (res["offsets"] <= hi).all()
