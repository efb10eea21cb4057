"""The kernel package: the speed profile under a load per unit mass g_n + k_n v^2 and a speed
cap at each vertex (the point mass is g_n = g, k_n = k_df, no cap), and the public lap_time's
batch of lines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import circle, tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.kernels import (
    FLAT_ROAD,
    KernelArgs,
    flat_load,
    geometry,
    lap_time_kernel,
    segment_times,
    speed_profile,
)
from racingline.laptime import MODE_ID, POINT_MASS, mu_array
from racingline.optimize.problem import LineProblem
from racingline.vehicle import G


def _profile(points, car, g_n=None, k_n=None, cap2=None, mode="flying"):
    p = np.ascontiguousarray(points, dtype=np.float64)
    n = len(p)
    k, d, v2, vlim2, t = (np.empty(n) for _ in range(5))
    geometry(p, mode != "open", k, d)
    fg, fk, fc = flat_load(n, car.k_downforce)
    g_n = fg if g_n is None else np.asarray(g_n, dtype=np.float64)
    k_n = fk if k_n is None else np.asarray(k_n, dtype=np.float64)
    cap2 = fc if cap2 is None else np.asarray(cap2, dtype=np.float64)
    mid = MODE_ID[mode]
    end2 = speed_profile(k, d, np.full(n, car.mu), g_n, k_n, cap2, car.k_drag,
                         car.power_per_mass, mid, v2, vlim2, t, np.empty((4, n)), POINT_MASS,
                         FLAT_ROAD)
    return np.sqrt(v2), segment_times(v2, d, mid, end2, t), k, d


def test_flat_load_is_the_point_mass_bit_for_bit():
    """g_n = g, k_n = k_df and no cap give exactly lap_time's figures (one discretisation)."""
    car = Vehicle.preset("formula")
    xy = tum_track("Monza").xy
    v, t, _, _ = _profile(xy, car)
    lap = lap_time(xy, car)
    assert t == lap.time_s
    np.testing.assert_array_equal(v, lap.v_mps)


@pytest.mark.parametrize("g_scale, k_extra", [(0.8, 0.0), (1.0, -0.002), (1.2, 0.004)])
def test_circle_under_another_load_matches_closed_form(g_scale, k_extra):
    """On a circle of R the speed is sqrt(mu g_n / (1/R - mu k_n)) (3.2 with the vertex's load:
    a banked or crested road changes g_n and k_n)."""
    car = Vehicle.preset("gt")
    radius = 80.0
    n = 1500
    g_n = np.full(n, G * g_scale)
    k_n = np.full(n, car.k_downforce + k_extra)
    v, t, _, _ = _profile(circle(radius, n), car, g_n, k_n)
    expect = math.sqrt(car.mu * g_n[0] / (1.0 / radius - car.mu * k_n[0]))
    np.testing.assert_allclose(v, expect, rtol=1e-6)
    assert t == pytest.approx(2 * math.pi * radius / expect, rel=1e-5)


def test_speed_cap_holds_and_braking_before_it_stays_within_grip():
    """A cap on a straight is never exceeded; the car brakes for it within its braking limit
    (2.17) and accelerates after it within its drive (2.16)."""
    car = Vehicle.preset("road")
    xy = tum_track("Spa").xy
    n = len(xy)
    free, t_free, k, d = _profile(xy, car)
    cap = np.full(n, np.inf)
    i = int(np.argmax(free))  # the fastest point
    cap[i - 3:i + 4] = (0.5 * free[i]) ** 2
    v, t, _, _ = _profile(xy, car, cap2=cap)
    assert v[i] == pytest.approx(0.5 * free[i], rel=1e-12)
    assert (v <= free + 1e-9).all() and t > t_free
    v2 = v * v
    before = np.arange(i - 60, i - 3)
    decel = (v2[before] - v2[before + 1]) / (2.0 * d[before])
    ag = car.mu * (G + car.k_downforce * v2[before + 1])
    limit = np.sqrt(np.maximum(ag ** 2 - (v2[before + 1] * k[before + 1]) ** 2, 0.0)) + \
        car.k_drag * v2[before + 1]
    assert (decel <= limit * (1 + 1e-9)).all() and decel.max() > 0.5 * limit.max()


def test_kernel_args_are_named():
    problem = LineProblem(tum_track("Monza"), Vehicle.preset("gt"))
    a = problem.kernel_args
    assert isinstance(a, KernelArgs)
    p = np.ascontiguousarray(problem.track.xy)
    lap = lap_time(p, problem.vehicle)
    assert lap_time_kernel(p, a.mu, a.kdf, a.kd, a.pm, a.mode, a.env, a.road) == lap.time_s
    np.testing.assert_array_equal(a.mu, mu_array(problem.vehicle, problem.n))


@pytest.mark.parametrize("mode", ["flying", "standing", "open"])
def test_batch_of_lines_equals_one_call_per_line(mode):
    """lap_time takes (k, n, 2) and gives, in parallel, exactly the single calls' results."""
    car = Vehicle.preset("formula")
    track = tum_track("Budapest")
    lo, hi = track.bounds(car.width_m)
    lines = np.stack([track.points(lo + (hi - lo) * f) for f in np.linspace(0.1, 0.9, 7)])
    batch = lap_time(lines, car, mode=mode)
    assert len(batch) == 7
    for line, res in zip(lines, batch, strict=True):
        one = lap_time(line, car, mode=mode)
        assert res.time_s == one.time_s and res.length_m == one.length_m and res.mode == mode
        for a, b in ((res.v_mps, one.v_mps), (res.s_m, one.s_m), (res.t_s, one.t_s),
                     (res.curvature_1pm, one.curvature_1pm)):
            np.testing.assert_array_equal(a, b)


def test_batch_names_the_bad_line():
    car = Vehicle.preset("gt")
    lines = np.stack([circle(50.0, 100)] * 3)
    lines[2, 5] = np.nan
    with pytest.raises(InputError, match="line 2 of the batch: point 5 is not finite"):
        lap_time(lines, car)
    with pytest.raises(InputError, match=r"\(k, n, 2\)"):
        lap_time(np.zeros((2, 3, 4, 2)), car)
