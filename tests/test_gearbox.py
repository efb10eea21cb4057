"""The car model's gearbox in the forward pass (`kernels.envelope.gearbox_step`): an up-shift's
band is charged only where the simulator's automatic, with its hysteresis, shifts; the lap time
stays continuous where a corner's slowest speed crosses a down-shift speed; and mintime's
gradient is exact there too (the charge's dependence on that speed included)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from racingline import Vehicle, lap_time
from racingline.optimize import LineProblem
from racingline.optimize.gradient import TimeGradient
from racingline.sim import dynamics_for
from racingline.sim.limit import limit_lap_time_s
from racingline.track import Track


def hairpins(radius: float, straight: float = 600.0, step: float = 2.0) -> np.ndarray:
    """A closed line: two straights joined by half circles of `radius`, vertices `step` apart."""
    r = radius
    pts = [(x, -r) for x in np.arange(0.0, straight, step)]
    pts += [(straight + r * math.cos(a), r * math.sin(a))
            for a in np.arange(-math.pi / 2, math.pi / 2, step / r)]
    pts += [(x, r) for x in np.arange(straight, 0.0, -step)]
    pts += [(r * math.cos(a), r * math.sin(a))
            for a in np.arange(math.pi / 2, 3 * math.pi / 2, step / r)]
    return np.array(pts)


def down_shift_speed(car: Vehicle, gear: int) -> float:
    d = dynamics_for(car)
    return d.shift_down_rpm * math.pi / 30.0 * d.wheel_radius_m / (d.gear_ratios[gear]
                                                                   * d.final_drive)


def shift_cost(line: np.ndarray, car: Vehicle) -> tuple[float, float]:
    """What the shifts cost a lap: (the car model, the simulated car's limit without the yaw
    term, which the model leaves out), against the same car with shifts that take no time."""
    still = car.replace(dynamics=replace(dynamics_for(car), shift_time_s=0.0))
    model = lap_time(line, car, model="car").time_s - lap_time(line, still, model="car").time_s
    limit = limit_lap_time_s(line, car, yaw=False) - limit_lap_time_s(line, still, yaw=False)
    return model, limit


def test_a_corner_left_in_its_gear_costs_no_shift():
    """The road car's hairpins at 40 m/s: above 5th gear's down-shift speed (39.3 m/s), so the
    simulator's gearbox stays in 5th and its exit shifts only into 6th; the car model charges
    the same (a model with no gear charged 4th's band as well: 0.097 s a lap against the
    car's 0.014). At 36.5 m/s the car drops to 4th and both charge that shift too."""
    car = Vehicle.preset("road")
    fast = hairpins(170.0)
    assert lap_time(fast, car, model="car").v_min_mps > down_shift_speed(car, 4)
    model, limit = shift_cost(fast, car)
    assert limit < 0.02
    assert model == pytest.approx(limit, abs=0.01)
    slow = hairpins(140.0)
    assert lap_time(slow, car, model="car").v_min_mps < down_shift_speed(car, 4) - 1.0
    model, limit = shift_cost(slow, car)
    assert limit > 0.08
    assert model == pytest.approx(limit, rel=0.1)


def test_lap_time_is_continuous_where_the_slowest_speed_crosses_a_down_shift_speed():
    """Between the two hairpins above the exit's 4th-to-5th shift appears (the car's lap jumps
    by about 0.09 s there); the model ramps its charge over 1 m/s of the slowest speed
    (DOWN_RAMP_MPS): each 0.25 m of radius lengthens the lap by about 0.01 s, and no step
    is twice the median (a charge switched on at the down-shift speed would be a 0.09 s step:
    mintime's line search sees no jump)."""
    car = Vehicle.preset("road")
    radii = np.arange(150.0, 170.0, 0.25)
    times = np.array([lap_time(hairpins(r), car, model="car").time_s for r in radii])
    steps = np.diff(times)
    assert (steps > 0.0).all()
    assert steps.max() < 2.0 * np.median(steps)


def test_gradient_is_exact_where_the_shift_charge_ramps():
    """On hairpins whose slowest speed is inside the down-shift ramp (the exit's band charged in
    part, and that part depending on the apex's speed), mintime's gradient matches central
    finite differences, at the apexes and along the exits."""
    car = Vehicle.preset("road")
    line = hairpins(160.0)
    v_min = lap_time(line, car, model="car").v_min_mps
    v_down = down_shift_speed(car, 4)
    assert v_down - 1.0 < v_min < v_down  # inside the ramp
    n = len(line)
    track = Track("hairpins", line, np.full(n, 5.0), np.full(n, 5.0))
    problem = LineProblem(track, car, model="car")
    rng = np.random.default_rng(3)
    raw = rng.normal(0.0, 0.2, n)
    o = np.convolve(np.r_[raw[-5:], raw, raw[:5]], np.ones(11) / 11, "valid")
    value, grad = TimeGradient(problem)(o)
    assert value == pytest.approx(problem.evaluate(o), rel=1e-13)
    v = lap_time(track.points(o), car, model="car").v_mps
    apexes = np.flatnonzero((v <= np.roll(v, 1)) & (v < np.roll(v, -1)))
    picks = np.unique(np.concatenate([apexes + k for k in (-2, -1, 0, 1, 2, 10, 30)]) % n)
    h = 1e-6
    scale = np.abs(grad).max()
    for i in picks:
        e = np.zeros(n)
        e[i] = h
        fd = (problem.evaluate(o + e) - problem.evaluate(o - e)) / (2 * h)
        assert grad[i] == pytest.approx(fd, rel=1e-3, abs=1e-4 * scale), (i, grad[i], fd)


def test_a_gearbox_that_readies_the_exits_gear_shifts_on_the_exit():
    """`shift_down_margin_mps` (racingline's TORCS robot's rule: down once the lower gear,
    that much faster, would be under shift_up_rpm): with 0.5 m/s the road car's 5th comes down
    at 40.8 m/s instead of 39.3, so the 39.5 m/s hairpins are left in 4th and their exits shift
    into 5th again, in the simulated car and in the model alike."""
    car = Vehicle.preset("road")
    ready = car.replace(dynamics=replace(dynamics_for(car), shift_down_margin_mps=0.5))
    line = hairpins(165.0)
    model, limit = shift_cost(line, car)
    model_r, limit_r = shift_cost(line, ready)
    assert limit_r > limit + 0.03
    assert model_r == pytest.approx(limit_r, rel=0.15)
    assert model_r > model + 0.03
