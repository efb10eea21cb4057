"""mintime: the exact gradient of the estimate and of its smoothed form (against finite
differences), for every lap mode, and the optimizer's guarantees (bounds, honesty, never worse
than its start, every mode, faster than the linear algorithm and the curvature family)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.optimize import LineProblem, optimize
from racingline.optimize.gradient import TimeGradient, _band_solve, preconditioner
from racingline.track import Track


def stage(club: Track) -> Track:
    """A point-to-point stage: the first 300 vertices of the club circuit."""
    return Track("stage", club.xy[:300], club.width_right_m[:300], club.width_left_m[:300],
                 closed=False)


def smooth_offsets(problem: LineProblem, seed: int = 1) -> np.ndarray:
    lo, hi = problem.bounds
    rng = np.random.default_rng(seed)
    raw = rng.normal(0.0, 1.5, problem.n)
    o = np.convolve(np.r_[raw[-5:], raw, raw[:5]], np.ones(11) / 11, "valid")
    return np.clip(o, lo, hi)


@pytest.mark.parametrize("car", ["formula", "gt", "road"])
@pytest.mark.parametrize("mode", ["flying", "standing", "open"])
def test_gradient_of_the_estimate_matches_finite_differences(car, mode):
    club = builtin_track("club")
    track = stage(club) if mode == "open" else club
    problem = LineProblem(track, Vehicle.preset(car), mode=mode)
    o = smooth_offsets(problem)
    grad_of = TimeGradient(problem)
    value, grad = grad_of(o)
    assert value == pytest.approx(problem.evaluate(o), rel=1e-13)  # the estimate itself
    rng = np.random.default_rng(2)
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
    assert central_ok >= 20  # away from the branch switches it is the derivative


@pytest.mark.parametrize("mode", ["flying", "standing", "open"])
@pytest.mark.parametrize("eps", [0.3, 0.03])
def test_smoothed_estimate_is_smooth_and_its_gradient_exact(mode, eps):
    """With eps > 0 every min is a soft minimum: directional derivatives match central
    differences tightly, in random directions (all offsets at once)."""
    club = builtin_track("club")
    track = stage(club) if mode == "open" else club
    problem = LineProblem(track, Vehicle.preset("gt"), mode=mode)
    o = smooth_offsets(problem, seed=3)
    grad_of = TimeGradient(problem)
    value, grad = grad_of(o, eps)
    exact = problem.evaluate(o)
    assert value > exact  # the soft minimum is below both speeds: a slower lap
    assert value < exact * (1 + 2 * eps)
    rng = np.random.default_rng(4)
    for _ in range(5):
        step = rng.normal(0.0, 1e-5, track.n)
        fd = (grad_of(o + step, eps)[0] - grad_of(o - step, eps)[0]) / 2
        assert grad @ step == pytest.approx(fd, rel=1e-5, abs=1e-12)


def test_smoothing_tends_to_the_estimate():
    track = builtin_track("club")
    problem = LineProblem(track, Vehicle.preset("formula"))
    o = smooth_offsets(problem)
    grad_of = TimeGradient(problem)
    exact = problem.evaluate(o)
    gaps = [grad_of(o, eps)[0] - exact for eps in (0.3, 0.1, 0.03, 0.01, 0.001)]
    assert all(a > b > 0 for a, b in zip(gaps, gaps[1:], strict=False))
    assert gaps[-1] < 1e-3 * exact


def test_mintime_is_honest_on_track_and_beats_linear_and_mincurv():
    track = tum_track("Budapest")
    car = Vehicle.preset("gt")
    res = optimize(track, car)  # mintime is the default
    assert res.method == "mintime"
    lo, hi = track.bounds(car.width_m)
    assert np.all(res.offsets >= lo) and np.all(res.offsets <= hi)
    assert res.time_s == lap_time(track.points(res.offsets), car).time_s
    for other in ("linear", "mincurv"):
        assert res.time_s < optimize(track, car, method=other).time_s


@pytest.mark.parametrize("mode", ["standing", "open"])
def test_mintime_from_rest(mode):
    """Standing starts and open stages: honest, on track, faster than the linear line."""
    club = builtin_track("club")
    track = stage(club) if mode == "open" else club
    car = Vehicle.preset("road")
    res = optimize(track, car, mode=mode)
    lo, hi = track.bounds(car.width_m)
    assert np.all(res.offsets >= lo) and np.all(res.offsets <= hi)
    assert res.time_s == lap_time(res.points, car, mode=mode).time_s
    assert res.lap.v_mps[0] == 0.0
    assert res.time_s < optimize(track, car, method="linear", mode=mode).time_s


def test_mintime_never_worse_than_its_start_and_time_only():
    track = builtin_track("oval")
    car = Vehicle.preset("road")
    start = optimize(track, car, method="linear", objective="curvature")
    res = optimize(track, car, method="mintime", init=start.offsets)
    assert res.time_s <= start.time_s
    with pytest.raises(InputError, match="minimises lap time"):
        optimize(track, car, method="mintime", objective="length")
    with pytest.raises(InputError, match="schedule"):
        optimize(track, car, method="mintime", schedule=[(0.1,)])


def test_mintime_is_deterministic():
    track = builtin_track("club")
    car = Vehicle.preset("formula")
    a = optimize(track, car)
    b = optimize(track, car)
    np.testing.assert_array_equal(a.offsets, b.offsets)


@pytest.mark.parametrize("n", [3, 4, 17, 400])
def test_preconditioner_solves_its_banded_system(n):
    """The banded Cholesky factor solves (I + c D2^T D2) z = x exactly (dense check)."""
    c = 10.0
    d2 = np.zeros((n - 2, n))
    for j in range(1, n - 1):
        d2[j - 1, j - 1:j + 2] = (1.0, -2.0, 1.0)
    m = np.eye(n) + c * d2.T @ d2
    x = np.random.default_rng(n).normal(size=n)
    z = x.copy()
    _band_solve(preconditioner(n, c), z)
    np.testing.assert_allclose(m @ z, x, rtol=0, atol=1e-10 * np.abs(x).max())
    assert preconditioner(n, 0.0).shape == (0, 3)


def test_curvature_preconditioner_finds_a_faster_line():
    """The default preconditioned run beats the same iterations without the preconditioner
    (Budapest, gt: 103.786 s against 103.813 s when measured)."""
    track = tum_track("Budapest")
    car = Vehicle.preset("gt")
    plain = optimize(track, car, precondition=0.0)
    res = optimize(track, car)
    assert res.time_s < plain.time_s - 0.01
    with pytest.raises(InputError, match="precondition"):
        optimize(track, car, precondition=-1.0)
