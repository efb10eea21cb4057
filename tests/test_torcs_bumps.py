"""The car model's calibration on a bumpy stretch (`CalibrationSettings.bump_step`): where the
plan's speed before a trouble spot is held down by the crests' and dips' caps, a lower grip
would not slow the car, so the next round caps the speed there instead (ole-road-1's climbing
S at 3.4-3.55 km, where the grip map went down to 0.6 and the car still left the road)."""

from __future__ import annotations

import dataclasses

import numpy as np

from racingline.torcs import calibration as C
from racingline.torcs import plan as P
from racingline.torcs.run import RaceResult
from racingline.track import Track
from racingline.vehicle import resolve_vehicle

N = 400


def _ring() -> tuple[Track, np.ndarray]:
    """A 300 m ring with a row of sharp crests over vertices 100-140 (heights at its edges)."""
    a = np.linspace(0.0, 2.0 * np.pi, N, endpoint=False)
    track = Track("ring", np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)]),
                  np.full(N, 6.0), np.full(N, 6.0))
    z = np.zeros(N)
    z[100:141] = 0.25 * (np.arange(41) % 4 == 2)  # a 0.25 m hump every fourth vertex
    return track, np.column_stack([z, z])


def _off_at(track: Track, spots: list[int]) -> RaceResult:
    """A 3-lap race whose car leaves the edges at each of the track's vertices `spots`."""
    n = 300
    tele = {"t_s": 5.0 + np.arange(n) * 0.1, "damage": np.zeros(n),
            "lateral_error_m": np.zeros(n), "edge_m": np.full(n, 2.0),
            "edge_min_m": np.full(n, -0.5), "v_mps": np.full(n, 40.0),
            "x_m": np.full(n, track.xy[0, 0]), "y_m": np.full(n, track.xy[0, 1])}
    for j, k in enumerate(spots):
        at = slice(100 + 60 * j, 110 + 60 * j)
        tele["x_m"][at], tele["y_m"][at] = track.xy[k]
        tele["edge_m"][at] = -0.5
    return RaceResult("racingline", "car", "ring", 3, 60.0, 180.0, 0.0, 40.0, telemetry=tele)


def test_a_spot_after_bumps_caps_the_speed_a_smooth_one_lowers_the_grip(monkeypatch) -> None:
    track, z = _ring()
    car = resolve_vehicle("gt")
    plans: list[P.Plan] = []

    def run_test(torcs, name, car, plan, laps, springs=2.0, note=""):
        plans.append(plan)
        res = _off_at(track, [130, 330])  # after the bumps, and on the smooth side
        return P.Test(plan.grip, res, False, "off", springs, plan.margin_m, None, "caps", plan)

    monkeypatch.setattr(C, "run_test", run_test)
    settings = dataclasses.replace(C.CAR_SETTINGS, model="point-mass")
    C.learn_grip(None, "ring", track, car, 1.0, rounds=2, z_m=z, settings=settings)
    first, second = plans
    free = P.road_plan(first, track, car, z, "road").v_mps
    held = first.v_mps < C.BOUND_SHARE * free
    length = track.length_m
    ahead = (track.s_m - track.s_m[130] + length / 2.0) % length - length / 2.0
    before = (ahead >= -settings.learn_before_m) & (ahead <= settings.learn_after_m)
    assert held[100:141].all() and not held[280:380].any()
    # the second round's caps: the first plan's speed x bump_step where the caps held it in
    # the spot's stretch, nowhere else (the smooth spot lowered the grip instead)
    cap = second.cap_mps
    assert cap is not None
    want = before & held
    assert np.allclose(cap[want], settings.bump_step * first.v_mps[want])
    assert np.all(np.isinf(cap[~want]))
    assert np.all(second.v_mps[want] <= settings.bump_step * first.v_mps[want] + 1e-9)
    # without bump_step no speed is capped for an edge spot
    plans.clear()
    off = dataclasses.replace(settings, bump_step=1.0)
    C.learn_grip(None, "ring", track, car, 1.0, rounds=2, z_m=z, settings=off)
    assert plans[1].cap_mps is None
