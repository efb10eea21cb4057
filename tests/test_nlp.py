"""The NLP reference optimizer (direct transcription, IPOPT through CasADi)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import need_module, tum_track

from racingline import Vehicle
from racingline.circuits import builtin_track
from racingline.optimize.problem import LineProblem
from racingline.track import Track
from racingline.vehicle import G

need_module("casadi", "nlp")

from racingline.optimize import (  # noqa: E402
    FAILED,
    LIMIT,
    SUCCESS,
    MethodResult,
    nlp,
    optimize,
)


def _car(name: str = "road") -> Vehicle:
    return Vehicle.preset(name)


@pytest.fixture(scope="module")
def oval() -> tuple[LineProblem, MethodResult]:
    problem = LineProblem(builtin_track("oval"), _car())
    return problem, nlp.run(problem)


def test_converges_within_bounds(oval: tuple[LineProblem, MethodResult]) -> None:
    problem, res = oval
    assert res.status == SUCCESS and res.message == "Solve_Succeeded"
    lo, hi = problem.bounds
    assert (res.offsets >= lo).all() and (res.offsets <= hi).all()
    assert res.evaluations == res.iterations > 0
    assert res.value == pytest.approx(problem.evaluate(res.offsets), rel=1e-12)
    # the speeds are free in the NLP: its objective is at most slightly optimistic
    assert res.info["nlp_time_s"] <= res.value * (1 + 1e-6)
    assert res.info["nlp_time_s"] > 0.97 * res.value


def test_beats_centre_line_and_linear(oval: tuple[LineProblem, MethodResult]) -> None:
    problem, res = oval
    centre = problem.track.centerline_offsets(problem.vehicle.width_m)
    assert res.value < problem.evaluate(centre)
    lin = optimize(problem.track, problem.vehicle, method="linear")
    assert res.value <= lin.time_s * 1.005


def test_pins_hold() -> None:
    problem = LineProblem(builtin_track("oval"), _car())
    lo, hi = problem.bounds
    pins = [(0, 0.0), (70, float(lo[70])), (130, float(0.5 * hi[130]))]
    object.__setattr__(problem, "pins", pins)
    res = nlp.run(problem)
    assert res.status == SUCCESS and res.message == "Solve_Succeeded"
    for i, off in pins:
        assert abs(res.offsets[i] - off) <= 1e-6


def test_open_stage() -> None:
    club = builtin_track("club")
    m = 300
    track = Track("club-open", club.xy[:m], club.width_right_m[:m], club.width_left_m[:m],
                  None, False)
    problem = LineProblem(track, _car(), mode="open")
    res = nlp.run(problem)
    assert res.status == SUCCESS and res.message == "Solve_Succeeded"
    assert res.info["v_mps"][0] == 0.0
    centre = track.centerline_offsets(problem.vehicle.width_m)
    assert res.value < problem.evaluate(centre)


def test_circle_speed_is_grip_limit() -> None:
    n, radius = 200, 100.0
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    xy = radius * np.column_stack([np.cos(ang), np.sin(ang)])
    ring = Track("ring", xy, np.full(n, 5.0), np.full(n, 5.0))
    car = Vehicle(name="plain", width_m=2.0, mass_kg=1000.0, mu=1.1, power_kw=150.0,
                  frontal_area_m2=2.0, drag_coefficient=0.0, downforce_coefficient=0.0)
    problem = LineProblem(ring, car)
    res = nlp.run(problem)
    assert res.status == SUCCESS and res.message == "Solve_Succeeded"
    p = problem.points(res.offsets)
    r_line = np.hypot(p[:, 0], p[:, 1])
    # the lap takes 2 pi sqrt(R / (mu g)): the inner edge all round is the fastest line
    assert r_line == pytest.approx(radius - 4.0, abs=1e-5)
    assert res.info["v_mps"] == pytest.approx(np.sqrt(car.mu * G * r_line), rel=1e-6)
    assert res.value == pytest.approx(res.info["nlp_time_s"], rel=1e-6)


def test_standing_start() -> None:
    problem = LineProblem(builtin_track("oval"), _car(), mode="standing")
    res = nlp.run(problem)
    assert res.status == SUCCESS and res.message == "Solve_Succeeded"
    assert res.info["v_mps"][0] == 0.0
    centre = problem.track.centerline_offsets(problem.vehicle.width_m)
    assert res.value < problem.evaluate(centre)
    flying = LineProblem(builtin_track("oval"), _car())
    assert res.value > flying.evaluate(res.offsets)  # a start from rest costs time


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
    problem = LineProblem(tum_track("Norisring"), _car("formula"))
    start = optimize(problem.track, problem.vehicle)
    res = nlp.run_isolated(problem, start.offsets)
    # from this line IPOPT (SPRAL) crashes in a restoration phase; the retry from 0.99 of the
    # start's speeds converges
    assert res.status == SUCCESS and res.message.endswith("Solve_Succeeded")
    assert abs(res.value / start.time_s - 1.0) < 5e-3
    lo, hi = problem.bounds
    assert (res.offsets >= lo).all() and (res.offsets <= hi).all()


def test_nlp_progress_follows_ipopt_iterations() -> None:
    """nlp's progress bar sat at "0 step" for the whole run: now mintime's stages (its start
    line) and then each IPOPT iteration, passed back from the child process, are events; the
    line is the one the run without a callback gives (the hook only reads the iterate)."""
    track, car = builtin_track("oval"), _car()
    events = []
    res = optimize(track, car, method="nlp", callback=events.append)
    assert events[0].stage == "start" and events[-1].done
    assert all(e.method == "nlp" for e in events)
    assert [e.step for e in events[1:-1]] == list(range(1, len(events) - 1))
    start = [e for e in events if e.stage.startswith("start line: ")]
    ipopt = [e for e in events if e.stage.startswith("IPOPT iteration ")]
    assert start and events.index(start[-1]) < events.index(ipopt[0])
    stages = [e.stage for e in events]  # the seconds before IPOPT's first iteration, too
    setup = [stages.index(k) for k in ("starting IPOPT's process", "building the NLP",
                                       "IPOPT starts")]
    assert events.index(start[-1]) < setup[0] < setup[1] < setup[2] < events.index(ipopt[0])
    assert [int(e.stage.split()[-1]) for e in ipopt] == list(range(len(ipopt)))
    assert len(ipopt) == res.iterations + 1  # IPOPT's iteration 0 is the start
    assert all(e.value > 0 for e in ipopt)
    plain = optimize(track, car, method="nlp")
    np.testing.assert_array_equal(res.offsets, plain.offsets)
    assert res.time_s == plain.time_s


def test_nlp_status_and_message_reach_the_result() -> None:
    """IPOPT's return status was lost on the way out of optimize, and so was the fallback to
    the start line: they are the result's status and message (and summary.json's)."""
    track, car = builtin_track("oval"), _car()
    ok = optimize(track, car, method="nlp")
    assert ok.status == SUCCESS and ok.success and ok.message == "Solve_Succeeded"
    assert ok.summary()["status"] == SUCCESS and ok.summary()["message"] == "Solve_Succeeded"
    # two IPOPT iterations: stopped at its limit, and never slower than the start line
    short = optimize(track, car, method="nlp", init="centerline", max_iter=2)
    assert short.status == LIMIT and not short.success
    assert short.message.startswith("Maximum_Iterations_Exceeded")
    assert short.iterations == 2
    centre = track.centerline_offsets(car.width_m)
    assert short.time_s <= LineProblem(track, car).evaluate(centre)


def test_ipopt_status_codes() -> None:
    assert nlp.ipopt_status("Solve_Succeeded") == SUCCESS
    assert nlp.ipopt_status("Solved_To_Acceptable_Level") == SUCCESS
    assert nlp.ipopt_status("Maximum_Iterations_Exceeded") == LIMIT
    assert nlp.ipopt_status("Maximum_CpuTime_Exceeded") == LIMIT
    assert nlp.ipopt_status("Restoration_Failed") == FAILED
    assert nlp.ipopt_status("Infeasible_Problem_Detected") == FAILED


# --- the car model (the car's own g-g-V envelope as constraints, nlp_car) ---------------------


@pytest.fixture(scope="module")
def club_car() -> tuple[LineProblem, object, MethodResult]:
    """The car-model NLP on club (gt) from mintime's car-model line, its usual start."""
    track, car = builtin_track("club"), _car("gt")
    start = optimize(track, car, model="car")
    problem = LineProblem(track, car, model="car")
    return problem, start, nlp.run(problem, start.offsets)


def test_car_model_converges_and_keeps_its_start(club_car) -> None:
    """IPOPT converges under the car model; the passes' time of its line is no worse than its
    start (mintime's car line) by more than 0.05 %, and its own objective is the passes'
    figure to a few per cent (its speeds are free)."""
    problem, start, res = club_car
    assert res.status == SUCCESS
    assert res.message in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    lo, hi = problem.bounds
    assert (res.offsets >= lo).all() and (res.offsets <= hi).all()
    assert res.value == problem.evaluate(res.offsets)
    assert res.value <= start.time_s * (1 + 5e-4)
    assert abs(res.info["nlp_time_s"] / res.value - 1.0) < 0.03


@pytest.mark.parametrize(("name", "car", "interp"), [("oval", "formula", "smooth"),
                                                     ("club", "road", "smooth"),
                                                     ("club", "formula", "linear")])
def test_car_model_speeds_are_the_passes_on_a_fixed_line(name: str, car: str,
                                                         interp: str) -> None:
    """With every offset pinned only the speeds are free: under the car model the NLP's
    constraints are the passes' own (drive at the segment start, traction there, braking at its
    end, the corner limit at every vertex, the up-shifts' cost), so its speeds are the passes'
    (the point mass's constraints would be 1-4 % off here), with the tables' corners rounded
    (the default) or linear as the passes read them (on club/gt's mintime line IPOPT's Newton
    steps stall at a kink of the linear tables: Maximum_Iterations_Exceeded; the formula car,
    the road car and the oval converge in 21-29 iterations to the passes' speeds within
    0.003 m/s)."""
    from racingline import lap_time

    track, vehicle = builtin_track(name), _car(car)
    line = optimize(track, vehicle, model="car").offsets
    problem = LineProblem(track, vehicle, model="car")
    object.__setattr__(problem, "pins", tuple((i, float(line[i])) for i in range(problem.n)))
    res = nlp.run(problem, line, envelope_interp=interp)
    assert res.status == SUCCESS
    v = lap_time(track.points(line), vehicle, model="car").v_mps
    assert np.abs(res.info["v_mps"] - v).max() < 0.02
    assert res.info["nlp_time_s"] == pytest.approx(problem.evaluate(line), rel=1e-4)


@pytest.mark.parametrize("mode", ["standing", "open"])
def test_car_model_from_rest(mode: str) -> None:
    """A standing lap (oval) and an open stage (club's first 300 points) under the car model:
    at rest at the start, converged, no slower than mintime's car line."""
    if mode == "standing":
        track = builtin_track("oval")
    else:
        club = builtin_track("club")
        track = Track("club-open", club.xy[:300], club.width_right_m[:300],
                      club.width_left_m[:300], None, False)
    car = _car("gt")
    start = optimize(track, car, model="car", mode=mode)
    res = nlp.run(LineProblem(track, car, model="car", mode=mode), start.offsets)
    assert res.status == SUCCESS
    assert res.info["v_mps"][0] == 0.0
    assert res.value <= start.time_s * (1 + 5e-4)


def test_car_model_through_optimize() -> None:
    """optimize(method="nlp", model="car"): timed by the car model's passes."""
    from racingline import lap_time

    track, car = builtin_track("oval"), _car("road")
    res = optimize(track, car, method="nlp", model="car")
    assert res.success
    assert res.time_s == lap_time(track.points(res.offsets), car, model="car").time_s
    assert res.summary()["model"] == "car"


def test_unknown_model_and_interpolation_are_one_line_errors() -> None:
    from racingline.errors import InputError

    track, car = builtin_track("oval"), _car()
    with pytest.raises(InputError, match="unknown model 'bogus'") as err:
        optimize(track, car, method="nlp", model="bogus")
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="envelope_interp: 'cubic'") as err:
        nlp.run(LineProblem(track, car, model="car"), envelope_interp="cubic")
    assert "\n" not in str(err.value)


def test_car_model_falls_back_to_the_other_interpolant(monkeypatch) -> None:
    """Under the car model a run that IPOPT does not converge with the default tables is
    solved once more with envelope_fallback from the same start, whose converged result counts
    and whose message names both; a converged first run, the point mass, or no fallback solve
    once."""
    track, car = builtin_track("oval"), _car("gt")
    start = optimize(track, car, model="car").offsets
    real = nlp.solve
    calls = []

    def failing_smooth(problem, init, *, envelope_interp, **kw):
        calls.append(envelope_interp)
        res = real(problem, init, envelope_interp=envelope_interp, **kw)
        if envelope_interp == "smooth":
            return res.replace(status=FAILED, message="Infeasible_Problem_Detected")
        return res

    monkeypatch.setattr(nlp, "solve", failing_smooth)
    problem = LineProblem(track, car, model="car")
    res = nlp.run(problem, start)
    assert calls == ["smooth", "bspline"]
    assert res.status == SUCCESS
    assert res.message == "smooth: Infeasible_Problem_Detected; bspline: Solve_Succeeded"
    assert np.isclose(res.value, problem.evaluate(res.offsets))
    calls.clear()
    res = nlp.run(problem, start, envelope_fallback=None)
    assert calls == ["smooth"] and res.status == FAILED
    calls.clear()
    nlp.run(LineProblem(track, car), optimize(track, car).offsets)
    assert calls == ["smooth"]  # the point mass has no tables


def test_a_crashed_solve_is_tried_again_inside_the_speed_constraints(monkeypatch, oval) -> None:
    """IPOPT's crash (a segfault of the child) is retried once from CRASH_SPEED_SCALE of the
    start's speeds, and the message says so; two crashes give the start line, FAILED."""
    problem, start = oval
    calls: list[dict] = []
    done = MethodResult(start.offsets, start.value, 7, 7, SUCCESS, "Solve_Succeeded")

    def child(prob, init, callback, options):
        calls.append(dict(options))
        return (None, -11) if len(calls) == 1 else (done, 0)

    monkeypatch.setattr(nlp, "_in_child", child)
    res = nlp.run_isolated(problem, start.offsets, speed_scale=0.5)
    assert [c.get("speed_scale") for c in calls] == [0.5, 0.5 * nlp.CRASH_SPEED_SCALE]
    assert res.status == SUCCESS
    assert res.message == "Crashed (exit status -11); from 0.99 of the start's speeds: " \
        "Solve_Succeeded"
    monkeypatch.setattr(nlp, "_in_child", lambda *a: (None, -11))
    res = nlp.run_isolated(problem, start.offsets)
    assert res.status == FAILED and res.message == "Crashed (exit status -11, then -11)"
    assert np.array_equal(res.offsets, problem.clip(start.offsets))
