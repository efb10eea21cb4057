"""The driven axle's differential in the car model (`[dynamics] differential`,
`differential_bias_ratio`): an open one puts down twice what the lighter-loaded wheel has
left beside its cornering force, a limited-slip one up to its torque bias ratio, a locked
one (the default) the axle's whole friction ellipse, as before."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from racingline import InputError, Vehicle
from racingline.dynamics import Dynamics, dynamics_for, dynamics_from_dict
from racingline.envelope import car_envelope
from racingline.kernels.envelope import E_DV2, engine
from racingline.vehicle import RHO, G

NF = 17  # the envelope's lateral-share nodes f^2 = i / (NF - 1)


def _car(**dyn) -> Vehicle:
    """The gt car without the tyres' cornering drag (the brute force below leaves it out)."""
    v = Vehicle.preset("gt")
    return v.replace(dynamics=replace(dynamics_for(v), **{"cornering_drag": "none", **dyn}))


def _node(env, j: int, i: int) -> tuple[float, float]:
    """(v, a_y) at the table's speed node j and lateral-share node i (no interpolation)."""
    v = math.sqrt(j * env.table[E_DV2])
    return v, env.ay_max_mps2(v) * math.sqrt(i / (NF - 1))


def _traction(env, v: float, ay: float) -> float:
    """The tyres' largest drive force per unit mass at (v, a_y): the passes' forward limit
    with the drag added back (where the engine gives more than the tyres)."""
    acc, _ = env.ax_limits_mps2(v, ay)
    return acc + env.vehicle.k_drag * v * v


def _open_by_search(car: Vehicle, v: float, ay: float) -> float:
    """The rear-drive car's largest drive force per unit mass through an open differential,
    found by brute force: each rear wheel drives with fx / 2, the lateral need of the rear
    axle shared between its two wheels in whatever way works best (searched on a grid), the
    front axle holding its share; the load transfer of the acceleration it gives."""
    d = car.dynamics
    m, w = car.mass_kg, v * v
    L = d.wheelbase_m
    lr, lf = L * d.front_weight_fraction, L * (1.0 - d.front_weight_fraction)
    kdf = 0.5 * RHO * car.frontal_area_m2 * car.downforce_coefficient
    mu = car.mu
    share = np.linspace(0.0, 1.0, 20001)

    def ok(fx: float) -> bool:
        ax = (fx - car.k_drag * w * m) / m
        fzf = m * G * lr / L - m * ax * d.cg_height_m / L + kdf * w * d.aero_front_fraction
        fzr = m * G * lf / L + m * ax * d.cg_height_m / L + kdf * w * (1 - d.aero_front_fraction)
        lat = m * ay * (d.cg_height_m - d.roll_centre_height_m) / d.track_width_m
        if m * ay * lr / L > mu * fzf:
            return False
        ci = mu * max(0.5 * fzr - lat * (1 - d.roll_stiffness_front_fraction), 0.0)
        co = mu * fzr - ci
        fy = m * ay * lf / L
        yi, yo = share * fy, (1.0 - share) * fy
        room = np.minimum(np.sqrt(np.maximum(ci * ci - yi * yi, 0.0)),
                          np.sqrt(np.maximum(co * co - yo * yo, 0.0)))
        room[(yi > ci) | (yo > co)] = -1.0
        return bool(room.max() >= fx / 2.0)

    lo, hi = 0.0, 4.0 * mu * m * (G + kdf * w / m)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo / m


def test_default_is_locked_and_unchanged():
    """The default is a locked differential, and naming it changes no figure of the
    envelope (the benchmark cars' lap times stay bit for bit)."""
    assert Dynamics().differential == "locked"
    for name in ("formula", "gt", "road"):
        v = Vehicle.preset(name)
        d = dynamics_for(v)
        assert d.differential == "locked"
        named = v.replace(dynamics=replace(d, differential="locked",
                                           differential_bias_ratio=7.0))
        assert np.array_equal(car_envelope(v).table, car_envelope(named).table)


def test_open_differential_costs_drive_only_while_cornering():
    """With lateral load transfer an open differential puts down less than the locked axle
    while cornering (the inner wheel, unloaded, limits both), the same straight ahead."""
    locked = car_envelope(_car())
    free = car_envelope(_car(differential="open"))
    for v in (8.0, 20.0, 35.0):
        assert _traction(free, v, 0.0) == pytest.approx(_traction(locked, v, 0.0), rel=1e-9)
        a_lock = _traction(locked, v, 0.7 * locked.ay_max_mps2(v))
        a_free = _traction(free, v, 0.7 * locked.ay_max_mps2(v))
        assert a_free < 0.9 * a_lock
    # the cornering limit itself only where the drive holds the drag: a little lower
    for v in (20.0, 50.0):
        assert free.ay_max_mps2(v) <= locked.ay_max_mps2(v)
        assert free.ay_max_mps2(v) > 0.98 * locked.ay_max_mps2(v)


def test_open_differential_against_a_brute_force_split():
    """At the table's nodes the open differential's drive is the brute-force optimum of the
    two wheels' equal drive with the rear axle's side force shared between them."""
    car = _car(differential="open")
    env = car_envelope(car)
    for j, i in ((3, 4), (3, 10), (5, 15), (8, 8), (8, 14)):  # below the up-shifts' bands
        v, ay = _node(env, j, i)
        if _traction(env, v, ay) >= 0.999 * engine(env.table, v * v)[0]:
            continue  # the engine limits there, not the tyres
        assert _traction(env, v, ay) == pytest.approx(_open_by_search(car, v, ay), rel=1e-6)


def test_limited_slip_lies_between_open_and_locked():
    """A limited-slip differential's drive grows with its torque bias ratio from the open
    one's (ratio 1, exactly) to the locked one's (a ratio beyond the wheels' grip ratio)."""
    v = 15.0
    locked = car_envelope(_car())
    ay = 0.8 * locked.ay_max_mps2(v)
    free = _traction(car_envelope(_car(differential="open")), v, ay)
    drives = [_traction(car_envelope(_car(differential="limited-slip",
                                          differential_bias_ratio=r)), v, ay)
              for r in (1.0, 1.5, 2.5, 1e6)]
    assert drives[0] == free
    # (read at one a_y, each table at its own share of its own ay_max: 1e-5 apart)
    assert free < drives[1] < drives[2] <= drives[3] * (1.0 + 1e-4)
    assert drives[3] == pytest.approx(_traction(locked, v, ay), rel=1e-9)


def test_front_and_all_wheel_drive_with_an_open_differential():
    """The differential acts on whichever axles are driven: an all-wheel-drive car with open
    differentials keeps more than a front-drive one, both less than locked."""
    v = 15.0
    for drive in ("front", "all"):
        lock = car_envelope(_car(drive=drive))
        ay = 0.7 * lock.ay_max_mps2(v)
        free = car_envelope(_car(drive=drive, differential="open"))
        assert _traction(free, v, ay) < _traction(lock, v, ay)
        assert _traction(free, v, 0.0) == pytest.approx(_traction(lock, v, 0.0), rel=1e-9)


@pytest.mark.parametrize("table, key", [
    ({"differential": "welded"}, "differential"),
    ({"differential": 2}, "differential"),
    ({"differential_bias_ratio": 0.5}, "differential_bias_ratio"),
    ({"differential_bias_ratio": float("inf")}, "differential_bias_ratio"),
    ({"differential_bias_ratio": "high"}, "differential_bias_ratio"),
])
def test_bad_values_are_one_line_errors(table, key):
    with pytest.raises(InputError) as err:
        dynamics_from_dict(table, "car.toml")
    msg = str(err.value)
    assert key in msg and "\n" not in msg and "car.toml" in msg
