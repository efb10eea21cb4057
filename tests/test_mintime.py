"""mintime: the exact gradient of the estimate (against finite differences) and the optimizer's
guarantees (bounds, honesty, never worse than its start, faster than the linear algorithm)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.optimize import LineProblem, optimize
from racingline.optimize.mintime import flying_time_and_gradient


def value_and_gradient(problem, o):
    n = problem.n
    _obj, _closed, mu, kdf, kd, pm, _mode = problem.kernel_args
    return flying_time_and_gradient(
        np.ascontiguousarray(o), problem.track.xy, np.ascontiguousarray(problem.track.normals),
        mu, kdf, kd, pm, np.empty((n, 2)), *(np.empty(n) for _ in range(5)), np.empty((n, 2)))


@pytest.mark.parametrize("car", ["formula", "gt", "road"])
def test_gradient_matches_finite_differences(car):
    track = builtin_track("club")
    problem = LineProblem(track, Vehicle.preset(car))
    lo, hi = problem.bounds
    rng = np.random.default_rng(1)
    raw = rng.normal(0.0, 1.5, track.n)
    o = np.clip(np.convolve(np.r_[raw[-5:], raw, raw[:5]], np.ones(11) / 11, "valid"), lo, hi)
    value, grad = value_and_gradient(problem, o)
    assert value == pytest.approx(problem.evaluate(o), rel=1e-12)
    h = 1e-6
    scale = np.abs(grad).max()
    central_ok = 0
    for i in rng.choice(track.n, 40, replace=False):
        e = np.zeros(track.n)
        e[i] = h
        up, down = problem.evaluate(o + e), problem.evaluate(o - e)
        # the estimate is piecewise smooth: at a branch switch within h the gradient is that
        # of one side, so it must match one of the one-sided differences
        sides = ((up - down) / (2 * h), (up - value) / h, (value - down) / h)
        errs = [abs(grad[i] - fd) for fd in sides]
        assert min(errs) <= 1e-3 * abs(sides[0]) + 1e-4 * scale, (i, grad[i], sides)
        central_ok += errs[0] <= 1e-4 * abs(sides[0]) + 1e-5 * scale
    assert central_ok >= 30  # away from the branch switches it is the derivative


def test_mintime_is_honest_on_track_and_beats_linear():
    track = tum_track("Budapest")
    car = Vehicle.preset("gt")
    res = optimize(track, car, method="mintime")
    lo, hi = track.bounds(car.width_m)
    assert np.all(res.offsets >= lo) and np.all(res.offsets <= hi)
    assert res.time_s == lap_time(track.points(res.offsets), car).time_s
    linear = optimize(track, car, method="linear")
    assert res.time_s < linear.time_s


def test_mintime_never_worse_than_its_start_and_flying_only():
    track = builtin_track("oval")
    car = Vehicle.preset("road")
    start = optimize(track, car, method="linear", objective="curvature")
    res = optimize(track, car, method="mintime", init=start.offsets)
    assert res.time_s <= start.time_s
    with pytest.raises(InputError, match="flying-lap time only"):
        optimize(track, car, method="mintime", objective="length")
