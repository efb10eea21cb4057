"""The curvature family: minimum curvature and shortest path as QPs (OSQP), Vamos's spring."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
from helpers import tum_track

from racingline import Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.objectives import objective
from racingline.optimize import LIMIT, SUCCESS, MethodResult, curvature, linear, optimize, spring
from racingline.optimize.problem import LineProblem
from racingline.track import Track


@cache
def car() -> Vehicle:
    return Vehicle.preset("gt")


def spa() -> Track:
    return tum_track("Spa")


def open_club() -> Track:
    t = builtin_track("club")
    k = 300
    return Track("club-open", t.xy[:k], t.width_right_m[:k], t.width_left_m[:k], closed=False)


@dataclass(frozen=True, eq=False)
class Pinned(LineProblem):
    pins: tuple = ()


def sk2(track: Track, o: np.ndarray) -> float:
    mode = "flying" if track.closed else "open"
    return objective(track.points(o), car(), "curvature", mode=mode)


def length(track: Track, o: np.ndarray) -> float:
    mode = "flying" if track.closed else "open"
    return objective(track.points(o), car(), "length", mode=mode)


METHODS = {
    "mincurv": lambda p: curvature.run_mincurv(p),
    "mincurv3": lambda p: curvature.run_mincurv(p, iterations=3),
    "shortest": lambda p: curvature.run_shortest(p),
    "spring": lambda p: spring.run(p),
}


def problem(track: Track, obj: str = "curvature", **kw) -> LineProblem:
    mode = "flying" if track.closed else "open"
    return Pinned(track, car(), obj, mode, **kw) if kw else LineProblem(track, car(), obj, mode)


def within(p: LineProblem, o: np.ndarray) -> bool:
    lo, hi = p.bounds
    return bool((o >= lo - 1e-12).all() and (o <= hi + 1e-12).all())


@pytest.mark.parametrize("name", ["club", "oval", "open"])
@pytest.mark.parametrize("method", sorted(METHODS))
def test_within_bounds_and_one_result_type(name, method):
    track = open_club() if name == "open" else builtin_track(name)
    p = problem(track)
    res = METHODS[method](p)
    assert isinstance(res, MethodResult)
    o = res.offsets
    assert o.shape == (track.n,) and within(p, o)
    assert res.value == pytest.approx(p.evaluate(o))
    assert isinstance(res.evaluations, int) and isinstance(res.iterations, int)
    assert res.message  # every run says how it ended
    # one QP is the whole method; three re-linearisations that still move the line stop at
    # their iteration limit, and say so
    assert res.status == SUCCESS or (method == "mincurv3" and res.status == LIMIT
                                     and "stopped at iterations=3" in res.message)


@pytest.mark.parametrize("name", ["club", "oval"])
def test_mincurv_beats_centre_and_matches_linear(name):
    track = builtin_track(name)
    p = problem(track)
    centre = track.centerline_offsets(car().width_m)
    one = curvature.run_mincurv(p)
    three = curvature.run_mincurv(p, iterations=3)
    ref = linear.run(p, centre).value
    assert sk2(track, one.offsets) < sk2(track, centre)
    assert sk2(track, three.offsets) <= sk2(track, one.offsets) + 1e-12
    assert sk2(track, three.offsets) <= 1.10 * ref
    # TUM's form of re-linearisation also improves on the centre line and never gets worse
    model = curvature.run_mincurv(p, iterations=3, relinearise="model")
    assert sk2(track, model.offsets) <= sk2(track, one.offsets) + 1e-12


def test_mincurv_on_spa_close_to_linear():
    track = spa()
    p = problem(track)
    centre = track.centerline_offsets(car().width_m)
    one = curvature.run_mincurv(p)
    three = curvature.run_mincurv(p, iterations=3)
    assert sk2(track, one.offsets) < sk2(track, centre)
    assert sk2(track, three.offsets) <= sk2(track, one.offsets)
    assert sk2(track, three.offsets) <= 1.10 * linear.run(p, centre).value


def test_oval_uses_full_width_through_half_circles():
    """On the discrete sum kappa^2 (vertices at fixed angles round each half circle) the
    optimum runs round the OUTSIDE kerb through the half circles (apex at the bound) and
    cuts in towards the middle at entry and exit; the linear algorithm finds the same line."""
    track = builtin_track("oval")
    p = problem(track)
    o = curvature.run_mincurv(p, iterations=3).offsets
    lo, hi = p.bounds
    n_s, n_c = 80, 50  # 400 m straights and 80 m half circles at 5 m (circuits._oval)
    for start in (n_s, 2 * n_s + n_c):
        apex = start + n_c // 2
        assert o[apex] == pytest.approx(lo[apex], abs=1e-6)  # at the bound at the apex
        assert o[start] > lo[start] + 2.0 and o[start + n_c - 1] > lo[start + n_c - 1] + 2.0
    assert o.max() - o.min() > 3.5  # uses the width
    ref = linear.run(p, track.centerline_offsets(car().width_m)).offsets
    assert np.abs(o - ref).max() < 0.5


def test_shortest_is_shortest():
    for track in (builtin_track("club"), builtin_track("oval")):
        centre = track.centerline_offsets(car().width_m)
        res = curvature.run_shortest(problem(track, "length"))
        mc = curvature.run_mincurv(problem(track))
        assert length(track, res.offsets) < length(track, centre)
        assert length(track, res.offsets) < length(track, mc.offsets)
        rw = curvature.run_shortest(problem(track, "length"), iterations=4)
        assert all(b <= a + 1e-9 for a, b in zip(rw.history, rw.history[1:],
                                                 strict=False))
        assert length(track, rw.offsets) <= length(track, res.offsets) + 1e-9


def test_spring_reduces_curvature():
    for track in (builtin_track("club"), builtin_track("oval")):
        centre = track.centerline_offsets(car().width_m)
        res = spring.run(problem(track))
        assert res.iterations == 500
        assert sk2(track, res.offsets) < sk2(track, centre)


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("name", ["club", "open"])
def test_pins_hold(method, name):
    track = open_club() if name == "open" else builtin_track(name)
    lo, hi = track.bounds(car().width_m)
    pins = ((10, float(hi[10])), (150, 0.0), (200, float(lo[200]) + 0.5))
    p = problem(track, pins=pins)
    o = METHODS[method](p).offsets
    for i, v in pins:
        assert abs(o[i] - v) <= 1e-6
    assert within(p, o)


def test_pin_off_track_is_an_input_error():
    from racingline.errors import InputError

    track = builtin_track("club")
    with pytest.raises(InputError):
        curvature.run_mincurv(problem(track, pins=((3, 100.0),)))


def test_open_track_is_not_wrapped():
    track = open_club()
    p = problem(track)
    centre = track.centerline_offsets(car().width_m)
    for method in ("mincurv", "spring"):
        o = METHODS[method](p).offsets
        assert sk2(track, o) < sk2(track, centre)
    o = curvature.run_shortest(problem(track, "length")).offsets
    assert length(track, o) < length(track, centre)
    # no wrap-around: the model has interior rows only and the ends are not tied together
    a, _, rows = curvature.curvature_model(track, centre)
    assert rows[0] == 1 and rows[-1] == track.n - 2
    assert a[:, [0, track.n - 1]].nnz == 2


@pytest.mark.parametrize("method", ["mincurv", "mincurv3", "spring"])
def test_faster_than_centre_on_spa(method):
    track = spa()
    p = problem(track)
    centre = track.centerline_offsets(car().width_m)
    o = METHODS[method](p).offsets
    t0 = lap_time(p.points(centre), car()).time_s
    assert lap_time(p.points(o), car()).time_s < t0


def test_shortest_on_spa():
    """Shorter than the centre line; its lap time is NOT lower than the centre line's on Spa
    (it hugs every inside kerb with sharp kinks), recorded here so a change shows up."""
    track = spa()
    centre = track.centerline_offsets(car().width_m)
    o = curvature.run_shortest(problem(track, "length")).offsets
    assert length(track, o) < length(track, centre)
    assert within(problem(track), o)


def assert_progress_moves(events, method):
    """Events from optimize: a start, the run's own steps, a last one (done); numbered steps,
    fractions that never go back and end at 1."""
    assert events[0].stage == "start" and events[0].fraction == 0.0
    assert events[-1].done and events[-1].fraction == 1.0
    assert all(e.method == method for e in events)
    inner = events[1:-1]
    assert len(inner) >= 2  # the bar moves during the run, not only at its end
    assert [e.step for e in inner] == list(range(1, len(inner) + 1))
    fractions = [e.fraction for e in events if e.fraction is not None]
    assert fractions == sorted(fractions)


@pytest.mark.parametrize("iterations", [1, 3])
def test_mincurv_progress_moves_within_and_across_qps(iterations):
    """mincurv's progress bar sat at "0 step" for the whole run (optimize passed it no
    callback): now each OSQP solve and refinement step reports, and each QP's end raises the
    fraction done."""
    events = []
    res = optimize(builtin_track("club"), car(), method="mincurv", iterations=iterations,
                   callback=events.append)
    assert_progress_moves(events, "mincurv")
    ends = [e for e in events if "sum kappa^2" in e.stage and not e.done]  # QP ends
    assert [e.fraction for e in ends] == [(k + 1) / iterations for k in range(len(ends))]
    assert any("OSQP" in e.stage for e in events)
    assert len(ends) == res.iterations
    # the line is the one the run without a callback gives
    np.testing.assert_array_equal(
        res.offsets, optimize(builtin_track("club"), car(), method="mincurv",
                              iterations=iterations).offsets)


def test_qp_messages_say_how_they_ended():
    p = problem(builtin_track("club"))
    one = curvature.run_mincurv(p)
    assert one.status == SUCCESS and one.message.startswith("1 QP;")
    assert "exact" in one.message or "unrefined" in one.message
    three = curvature.run_mincurv(p, iterations=3, tol_m=1e9)  # converged at once
    assert three.status == SUCCESS and three.iterations == 1
    assert "converged" in three.message
    assert one.info["best_iteration"] == 1 and one.info["qp_iterations"] > 0
