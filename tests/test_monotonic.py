"""More grip, more power or less mass never gives a slower lap (property tests).

Tolerance: the explicit passes are not monotone to the last bit. Near a point at its grip limit
the tangential grip left, sqrt(a_grip^2 - (v^2 kappa)^2), has an infinite slope, so a change of
1e-13 in mu or mass can move a lap by up to ~2e-10 (relative) either way. 1e-9 is far below
any real effect and far above that noise.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import CARS, tum_track
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from racingline import Vehicle, lap_time
from racingline.circuits import builtin_track

PROPERTY = settings(max_examples=30, deadline=None, derandomize=True, database=None)
NOISE = 1e-9

#: a property that makes the car better when raised (mu, power) or lowered (mass)
IMPROVE = {"mu": 1.0, "power_kw": 1.0, "mass_kg": -1.0}


@pytest.fixture(scope="module", params=["club", "Budapest"])
def track(request):
    return builtin_track("club") if request.param == "club" else tum_track(request.param)


presets = st.sampled_from(CARS).map(Vehicle.preset)
random_cars = st.builds(
    Vehicle, name=st.just("random"), width_m=st.just(1.9),
    mass_kg=st.floats(500.0, 2500.0), mu=st.floats(0.6, 2.0), power_kw=st.floats(40.0, 1000.0),
    frontal_area_m2=st.floats(1.0, 3.0), drag_coefficient=st.floats(0.2, 1.2),
    downforce_coefficient=st.floats(0.0, 3.5))
cars = st.one_of(presets, random_cars)


def improved(car: Vehicle, field: str, factor: float) -> Vehicle:
    value = getattr(car, field)
    return car.replace(**{field: value * factor ** IMPROVE[field]})


def top_speed(car: Vehicle) -> float:
    return (car.power_per_mass / car.k_drag) ** (1.0 / 3.0)


def settled(lap, car: Vehicle) -> bool:
    """False where the flying lap runs above the drag-limited top speed: the known bug pinned
    by test_lighter_car_slower_when_flying_lap_starts_above_top_speed below."""
    return lap.mode != "flying" or lap.v_max_mps <= top_speed(car) * (1 + 1e-9)


def check_not_slower(track, car, field, factor, mode):
    better_car = improved(car, field, factor)
    worse = lap_time(track.xy, car, mode=mode)
    better = lap_time(track.xy, better_car, mode=mode)
    assume(settled(worse, car) and settled(better, better_car))
    assert better.time_s <= worse.time_s * (1 + NOISE), (field, factor, mode)
    if field == "mu" and factor >= 1.01:  # every corner's grip limit rises
        assert better.time_s < worse.time_s, (field, factor, mode)


@PROPERTY
@given(car=cars, field=st.sampled_from(sorted(IMPROVE)), factor=st.floats(1.0, 3.0),
       mode=st.sampled_from(["flying", "standing"]))
def test_better_car_never_slower(track, car, field, factor, mode):
    check_not_slower(track, car, field, factor, mode)


@PROPERTY
@given(car=presets, field=st.sampled_from(sorted(IMPROVE)),
       rel=st.floats(1e-9, 1e-3), mode=st.sampled_from(["flying", "standing", "open"]))
def test_small_improvements_never_slower(track, car, field, rel, mode):
    """Small steps probe the passes' min/clip branches, where a non-monotone update would
    show first."""
    check_not_slower(track, car, field, 1.0 + rel, mode)


@PROPERTY
@given(car=presets, factor=st.floats(1.001, 2.0))
def test_more_grip_everywhere_raises_every_speed(track, car, factor):
    """Pointwise: the flying profile of a grippier car is nowhere lower (factors of 1 + 1e-16
    can lower single speeds by ~1e-9, the noise of the module docstring)."""
    worse = lap_time(track.xy, car)
    better = lap_time(track.xy, car.replace(mu=car.mu * factor))
    assert np.all(better.v_mps >= worse.v_mps * (1 - 1e-9))


@PROPERTY
@given(car=presets, lo=st.floats(0.3, 1.0), where=st.floats(0.0, 0.9),
       mode=st.sampled_from(["flying", "standing"]))
def test_less_grip_on_part_of_the_track_never_faster(track, car, lo, where, mode):
    scale = np.ones(track.n)
    a = int(where * track.n)
    scale[a: a + track.n // 10] = lo
    base = lap_time(track.xy, car, mode=mode)
    wet = lap_time(track.xy, car, mode=mode, mu_scale=scale)
    assert wet.time_s >= base.time_s * (1 - NOISE)


def test_lighter_car_slower_when_flying_lap_starts_above_top_speed():
    """Oval, a low-power high-grip car: the slowest grip limit (44 m/s) is above v_top (40.5
    m/s, the same for any mass). Both flying laps should be L / v_top; the package gives
    32.1552 s for 500 kg and 32.1607 s for 250 kg (speeds above v_top all round)."""
    track = builtin_track("oval")
    heavy = Vehicle(name="x", width_m=1.9, mass_kg=500.0, mu=2.0, power_kw=40.0,
                    frontal_area_m2=1.0, drag_coefficient=1.0, downforce_coefficient=1.0)
    light = heavy.replace(mass_kg=250.0)
    assert top_speed(light) == pytest.approx(top_speed(heavy), rel=1e-12)
    t_heavy = lap_time(track.xy, heavy).time_s
    t_light = lap_time(track.xy, light).time_s
    assert t_light <= t_heavy * (1 + NOISE)
