"""The learnt margin of the car model's calibration (`CalibrationSettings.learn_margin_m`):
where a round's car left the edges at a spot whose grip an earlier round had already lowered,
the next rounds' line keeps more margin there (`plan.plan_line(narrow_m=...)`), on the bumpy
corner of ole-road-1 where a slower car still went off."""

from __future__ import annotations

import dataclasses

import numpy as np

from racingline.torcs import calibration as C
from racingline.torcs import plan as P
from racingline.torcs.run import RaceResult
from racingline.track import Track
from racingline.vehicle import resolve_vehicle


def _ring(n: int = 200, radius: float = 300.0, half_width: float = 6.0) -> Track:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return Track("ring", np.column_stack([radius * np.cos(a), radius * np.sin(a)]),
                 np.full(n, half_width), np.full(n, half_width))


def _off_at(track: Track, k: int | None) -> RaceResult:
    """A 3-lap race whose car leaves the edges once, at the track's vertex `k` (None: never)."""
    n = 300
    tele = {"t_s": 5.0 + np.arange(n) * 0.1, "damage": np.zeros(n),
            "lateral_error_m": np.zeros(n), "edge_m": np.full(n, 2.0),
            "edge_min_m": np.full(n, 1.0), "v_mps": np.full(n, 40.0),
            "x_m": np.full(n, track.xy[0, 0]), "y_m": np.full(n, track.xy[0, 1])}
    if k is not None:
        tele["x_m"][150:160], tele["y_m"][150:160] = track.xy[k]
        tele["edge_m"][150:160] = -0.5
        tele["edge_min_m"][:] = -0.5
    return RaceResult("racingline", "car", "ring", 3, 60.0, 180.0, 0.0, 40.0, telemetry=tele)


def test_off_edges_finds_each_episode() -> None:
    track = _ring()
    assert list(C.off_edges(_off_at(track, 40), track)) == [40]
    assert len(C.off_edges(_off_at(track, None), track)) == 0


def test_the_margin_grows_where_a_lowered_spot_is_left_again(monkeypatch) -> None:
    track = _ring()
    seen: list[np.ndarray | None] = []

    def plan_line(track, vehicle, grip, margin_m, narrow_m=None, **k):
        seen.append(None if narrow_m is None else narrow_m.copy())
        return P.Plan(grip, np.zeros((track.n, 2)), np.zeros(track.n), 60.0, profile="caps",
                      model="car")

    def run_test(torcs, name, car, plan, laps, springs=2.0, note=""):
        res = _off_at(track, 40)  # off at vertex 40, whatever the plan
        return P.Test(plan.grip, res, False, "off", springs, plan.margin_m, None, "caps", plan)

    monkeypatch.setattr(C, "plan_line", plan_line)
    monkeypatch.setattr(C, "run_test", run_test)

    class Car:
        name = "car"

    C.learn_grip(None, "ring", track, Car(), 1.0, rounds=5, settings=C.CAR_SETTINGS)
    s = C.CAR_SETTINGS
    # round 1: no margin; the first time off at 40 lowers the grip there, and only a second
    # time off at a lowered spot widens the margin: from round 3 on, 0.5 m more each round
    assert seen[0] is None and seen[1] is None
    step = track.length_m / track.n
    for r, want in ((2, 0.5), (3, 1.0), (4, 1.5)):
        narrow = seen[r]
        assert narrow[40] == want
        near = np.flatnonzero(narrow > 0)
        # around the spot only: learn_margin_around_m either side
        assert len(near) <= 2 * s.learn_margin_around_m / step + 1
        assert np.all(np.abs(((near - 40 + track.n // 2) % track.n) - track.n // 2) * step
                      <= s.learn_margin_around_m + 1e-9)
    # the point mass's settings never widen
    seen.clear()
    C.learn_grip(None, "ring", track, Car(), 1.0, rounds=4, settings=C.DEFAULT_SETTINGS)
    assert all(n is None for n in seen)
    # and the margin stops at learn_margin_max_m
    seen.clear()
    C.learn_grip(None, "ring", track, Car(), 1.0, rounds=9,
                 settings=dataclasses.replace(s, learn_margin_max_m=1.2))
    assert max(n.max() for n in seen if n is not None) == 1.2


def test_plan_line_keeps_the_extra_margin() -> None:
    """A narrowed stretch moves the line inward there by the extra margin, never so far that
    the car has less than a metre of the track."""
    # a chicane-like ring: the line would use the full width in the corners
    n = 240
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = 150.0 + 25.0 * np.cos(3.0 * a)
    track = Track("wavy", np.column_stack([r * np.cos(a), r * np.sin(a)]),
                  np.full(n, 6.0), np.full(n, 6.0))
    car = resolve_vehicle("gt")
    wide = P.plan_line(track, car, 1.0, 0.5, model="point-mass")
    normals = track.normals
    offset0 = np.einsum("ij,ij->i", wide.points - track.xy, normals)
    tight = P.plan_line(track, car, 1.0, 0.5, model="point-mass", narrow_m=np.full(n, 1.5))
    offset1 = np.einsum("ij,ij->i", tight.points - track.xy, normals)
    half = 6.0 - car.width_m / 2.0 - 0.5
    assert np.abs(offset0).max() > half - 0.2  # the line used the width
    assert np.abs(offset1).max() <= half - 1.5 + 1e-6
    assert tight.estimate_s > wide.estimate_s  # a narrower track is slower
    # more than the track has: the cut leaves the car a metre each side
    huge = P.plan_line(track, car, 1.0, 0.5, model="point-mass", narrow_m=np.full(n, 9.0))
    offset2 = np.einsum("ij,ij->i", huge.points - track.xy, normals)
    assert np.abs(offset2).max() <= 0.5 + 1e-6
