"""The race the calibration keeps (`calibration.preference`): with the car model's settings the
fastest clean test whose best lap is within `follow_tolerance` of its plan's estimate (a plan
the car follows), before faster ones it does not follow; with the point mass's the fastest
clean test, as before."""

from __future__ import annotations

import dataclasses

import numpy as np

from racingline.torcs import calibration as C
from racingline.torcs import plan as P
from racingline.torcs.run import RaceResult


def _race(best_lap_s: float | None) -> RaceResult:
    return RaceResult("racingline", "car", "ring", 3, best_lap_s, None, 0.0, 40.0)


def _plan(grip: float, estimate_s: float) -> P.Plan:
    return P.Plan(grip, np.zeros((3, 2)), np.zeros(3), estimate_s, profile="caps", model="car")


def test_a_followed_plan_before_a_faster_one_it_does_not_follow() -> None:
    car, pm = C.CAR_SETTINGS, C.DEFAULT_SETTINGS
    assert car.follow_tolerance == 0.02 and pm.follow_tolerance is None
    followed = (_plan(0.90, 60.0), _race(61.1))  # +1.83 %
    faster = (_plan(1.05, 57.0), _race(60.5))  # +6.1 %: above what the car follows
    assert C.preference(*followed, car) < C.preference(*faster, car)
    assert C.preference(*faster, pm) < C.preference(*followed, pm)
    # of two it follows (or two it does not), the faster; a lap under the plan counts too
    under = (_plan(0.96, 60.0), _race(59.2))  # -1.33 %
    assert C.preference(*under, car) < C.preference(*followed, car)
    slow = (_plan(0.80, 55.0), _race(62.0))
    assert C.preference(*faster, car) < C.preference(*slow, car)
    # just outside the tolerance is not followed
    assert C.preference(_plan(1.0, 100.0), _race(102.01), car)[0]
    assert not C.preference(_plan(1.0, 100.0), _race(101.99), car)[0]
    # a race with no lap sorts last
    assert C.preference(*slow, car) < C.preference(_plan(0.9, 60.0), _race(None), car)


def test_calibrate_keeps_the_followed_race(monkeypatch) -> None:
    """The scan races grips 0.90, 0.96, 1.02 (all clean); 1.02 laps fastest but 4 % over its
    plan: the car model's calibration keeps 0.96, the point mass's 1.02."""
    laps = {0.90: (60.0, 61.0), 0.96: (59.0, 60.1), 1.02: (57.5, 59.8)}

    def plan_line(track, vehicle, grip, margin, **k):
        return _plan(grip, laps[round(grip, 2)][0])

    def run_test(torcs, name, car, plan, n, springs=2.0, note=""):
        res = _race(laps[round(plan.grip, 2)][1])
        return P.Test(plan.grip, res, True, "clean", springs, plan.margin_m, None,
                      plan.profile, plan)

    monkeypatch.setattr(C, "plan_line", plan_line)
    monkeypatch.setattr(C, "run_test", run_test)

    class Car:
        name = "car"

    # none of the scan followed: the car model's calibration races the lower grips (0.81
    # is followed, so it stops there) and keeps 0.81; the point mass's does not lower
    laps.update({0.90: (60.0, 62.0), 0.96: (59.0, 61.5), 0.81: (61.5, 62.3)})
    plan, res, tests = C.calibrate(None, "ring", None, Car(), 3, settings=C.CAR_SETTINGS)
    assert [round(t.grip, 2) for t in tests] == [0.90, 0.96, 1.02, 0.81]
    assert round(plan.grip, 2) == 0.81 and res.best_lap_s == 62.3
    tol = dataclasses.replace(C.CAR_SETTINGS, follow_tolerance=None)
    plan, res, tests = C.calibrate(None, "ring", None, Car(), 3, settings=tol)
    assert len(tests) == 3 and plan.grip == 1.02
    laps.update({0.90: (60.0, 61.0), 0.96: (59.0, 60.1)})
    for settings, grip in ((C.CAR_SETTINGS, 0.96),
                           (dataclasses.replace(C.CAR_SETTINGS, follow_tolerance=None), 1.02)):
        plan, res, tests = C.calibrate(None, "ring", None, Car(), 3, settings=settings)
        assert plan.grip == grip and res.best_lap_s == laps[grip][1]
        assert [t.estimate_s for t in tests] == [laps[g][0] for g in (0.90, 0.96, 1.02)]


def test_with_no_clean_test_the_race_is_the_one_that_went_furthest(monkeypatch) -> None:
    """ole-road-1: no test of the scan or of its chain is clean; the race kept is the one
    with the most laps, then the least damage, then the fastest lap (it was the scan's last,
    which raced no lap)."""
    from racingline.track import Track

    def damaged(grip: float, laps: int, damage: float, best: float | None) -> P.Test:
        res = RaceResult("racingline", "car", "ring", laps, best, None, damage, 40.0)
        plan = _plan(grip, 60.0)
        return P.Test(grip, res, False, f"damage {damage:.0f}", 2.0, P.MARGIN_M, None,
                      "caps", plan)

    scan = [damaged(0.90, 1, 500.0, None), damaged(0.81, 3, 284.0, 75.9),
            damaged(0.73, 0, 0.0, None)]
    chain = [damaged(0.75, 3, 3255.0, 77.6), damaged(0.75, 3, 137.0, 60.6),
             damaged(0.75, 3, 298.0, 60.1)]
    monkeypatch.setattr(C, "learn_grip", lambda *a, **k: (chain[-1].plan, chain[-1].result,
                                                          chain))
    a = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    track = Track("ring", np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)]),
                  np.full(200, 6.0), np.full(200, 6.0))
    plan, res, tests = C.learn_chains(None, "ring", track, None, scan[-1].plan,
                                      scan[-1].result, scan, 3, settings=C.CAR_SETTINGS)
    assert res is chain[1].result and plan is chain[1].plan and len(tests) == 6
    # an undamaged race off the edges, all laps done, comes first
    assert C.unclean_preference(RaceResult("r", "c", "t", 3, 70.0, None, 0.0, 40.0)) < \
        C.unclean_preference(chain[1].result)
    # a race with no timed lap comes after any with one, whatever its laps and damage
    assert C.unclean_preference(chain[1].result) < \
        C.unclean_preference(RaceResult("r", "c", "t", 3, None, None, 53.0, 40.0))
