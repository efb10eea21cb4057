"""mintime: the exact gradient of the estimate and of its smoothed form (against finite
differences), for every lap mode, and the optimizer's guarantees (bounds, honesty, never worse
than its start, every mode, faster than the linear algorithm and the curvature family, no
worse on a finer resampling: the coarse-to-fine step keeps the coarse line's shape)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.optimize import LineProblem, optimize
from racingline.optimize.gradient import TimeGradient, _band_solve, preconditioner
from racingline.optimize.mintime import DENT_CURVATURE, prolong
from racingline.track import Track, offsets_from_line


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


def arc_stage(n: int = 141) -> Track:
    """An open half-turn: a centre line on a circle of radius 20 m from 20 to 160 degrees,
    15 m of road each side (the inner edge 5 m from where the normals meet)."""
    theta = np.radians(np.linspace(20.0, 160.0, n))
    xy = 20.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    return Track("arc", xy, np.full(n, 15.0), np.full(n, 15.0), closed=False)


def test_prolong_keeps_the_coarse_line_straight_where_the_normals_converge():
    """A straight chord across the turn (12 m inside the centre line at the apex) stays
    straight on the finer level: its points stay on the chord. Giving removed vertices their
    neighbours' mean offset, as before, puts them 1.3 mm off it at the apex, where its points
    are 0.14 m apart: a zigzag of curvature 0.125 1/m (an 8 m radius) on a straight line."""
    fine = LineProblem(arc_stage(), Vehicle.preset("gt"), mode="open")
    coarse, index = fine.coarsen()
    chord = np.array([[-30.0, 8.0], [0.0, 8.0], [30.0, 8.0]])
    o = prolong(coarse, offsets_from_line(coarse.track, chord), fine, index)
    np.testing.assert_allclose(fine.points(o)[:, 1], 8.0, atol=1e-6)
    curv = lap_time(fine.points(o), fine.vehicle, mode="open").curvature_1pm
    assert np.abs(curv).max() < 1e-6


def test_prolong_dents_the_line_inside_a_narrowing_instead_of_clipping_a_kink():
    """A line along the left edge of a straight, 2 m spacing, where the road narrows by 5 cm
    at one vertex that the coarse level did not have: the finer line moves inside the bound
    with a smooth dent (curvature at most about DENT_CURVATURE); a clip there would leave a
    kink of 0.025 1/m (the curvature of a 40 m radius) on the straight."""
    n = 201
    left = np.full(n, 5.0)
    left[101] -= 0.05
    xy = np.column_stack([2.0 * np.arange(n), np.zeros(n)])
    fine = LineProblem(Track("straight", xy, np.full(n, 5.0), left, closed=False),
                       Vehicle.preset("gt"), mode="open")
    coarse, index = fine.coarsen()
    assert 101 not in index
    lo, hi = fine.bounds
    o = prolong(coarse, coarse.bounds[1], fine, index)
    assert np.all(o <= hi) and np.all(o >= lo)
    assert o[101] == pytest.approx(hi[101])
    curv = lap_time(fine.points(o), fine.vehicle, mode="open").curvature_1pm
    assert np.abs(curv).max() < 1.3 * DENT_CURVATURE
    clipped = np.minimum(np.full(n, hi[0]), hi)
    kink = lap_time(fine.points(clipped), fine.vehicle, mode="open").curvature_1pm
    assert np.abs(kink).max() > 0.02


def test_mintime_on_a_finer_resampling_is_no_slower_than_at_native_spacing():
    """Issue 16: Spa resampled at 2 m with the formula car gave 103.895 s against 101.606 s at
    the native 5 m, with a zigzag at La Source (curvature +0.60 then -0.65 1/m on adjacent
    points). A finer resampling may differ by the spacing effect only (about 0.1 %); the line
    through La Source stays smooth (|curvature| below 0.1 1/m, a 10 m radius)."""
    track = tum_track("Spa")
    car = Vehicle.preset("formula")
    native = optimize(track, car)
    fine_track = track.resample(2.0)
    fine = optimize(fine_track, car)
    assert fine.time_s <= 1.001 * native.time_s, (fine.time_s, native.time_s)
    la_source = (fine_track.s_m > 370.0) & (fine_track.s_m < 440.0)
    assert np.abs(fine.lap.curvature_1pm[la_source]).max() < 0.1
