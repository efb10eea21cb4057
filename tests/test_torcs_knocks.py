"""The car model's calibration where the scan is only knocked by the road (CAR_SETTINGS'
knock_start): a test damaged only where the car was on its line (a dip, a landing) starts
the learning chain at its own grip, learnt from it (the knocks' speed caps), with the lower
grips' races as more rounds; a test with a hit off its line does not."""

from __future__ import annotations

import dataclasses

import numpy as np

from racingline.torcs import calibration as C
from racingline.torcs import plan as P
from racingline.torcs.run import RaceResult
from racingline.track import Track


def _test(grip: float, hits: list[tuple[int, float, float]], laps: int = 3) -> P.Test:
    """A test race whose damage grows at samples `hits` (index, lateral error, edge)."""
    n = 400
    tele = {"t_s": np.arange(n) * 0.1, "damage": np.zeros(n), "lateral_error_m": np.zeros(n),
            "edge_m": np.full(n, 2.0), "edge_min_m": np.full(n, 1.0),
            "x_m": np.cos(np.arange(n) * 0.0157) * 300.0,
            "y_m": np.sin(np.arange(n) * 0.0157) * 300.0, "v_mps": np.full(n, 40.0)}
    for k, lat, edge in hits:
        tele["damage"][k:] += 5.0
        tele["lateral_error_m"][k] = lat
        tele["edge_m"][k] = edge
    res = RaceResult("racingline", "car", "ring", laps, 60.0, 180.0, tele["damage"][-1], 40.0,
                     telemetry=tele)
    ok = laps == 3 and not hits
    return P.Test(grip, res, ok, "clean" if ok else "damage", 2.0, P.MARGIN_M, None, "caps")


def test_knocked_only():
    s = C.CAR_SETTINGS
    assert C.knocked_only(_test(0.9, [(100, 0.65, 0.8), (300, -0.2, 1.0)]), 3, s)
    assert not C.knocked_only(_test(0.9, [(100, 0.65, 0.8), (300, 8.0, -5.0)]), 3, s)
    assert not C.knocked_only(_test(0.9, [(100, 0.1, 0.8)], laps=2), 3, s)
    assert not C.knocked_only(_test(0.9, []), 3, s)  # clean
    # the point mass's settings: a knock is the road's only within 0.6 m of the line
    assert not C.knocked_only(_test(0.9, [(100, 0.65, 0.8)]), 3, C.DEFAULT_SETTINGS)


def test_chain_starts_at_the_knocked_grip(monkeypatch):
    a = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    track = Track("ring", np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)]),
                  np.full(200, 6.0), np.full(200, 6.0))
    knocked = _test(0.9, [(100, 0.65, 0.8)])
    off = _test(0.96, [(100, 0.1, 0.8), (200, 9.0, -5.0)])
    scan = [knocked, off, _test(1.02, [(50, 12.0, -5.0)], laps=1)]
    seen = []

    def learn_grip(torcs, name, track, vehicle, grip, laps, rounds=None, seed=None, **k):
        seen.append((grip, rounds, seed, k["profile"]))
        return None, knocked.result, []

    monkeypatch.setattr(C, "learn_grip", learn_grip)
    plan = P.Plan(1.02, None, None, 59.0, profile="caps", model="car")
    s = C.CAR_SETTINGS
    # after the two wing tests, the knocked chain takes the lower grips' races: the budget
    C.learn_chains(None, "ring", track, None, plan, scan[-1].result, scan, 3,
                   settings=s, spent=2)
    assert seen == [(0.9, s.learn_rounds + s.lower_times, knocked.result, "caps")]
    assert 2 + len(s.grip_scan) + s.lower_times + s.learn_rounds == s.test_budget == 12
    # without wing tests the chain has the budget's rounds the scan left
    seen.clear()
    C.learn_chains(None, "ring", track, None, plan, scan[-1].result, scan, 3, settings=s)
    assert seen == [(0.9, 12 - len(scan), knocked.result, "caps")]
    # without a knocked test the chain starts above the scan's best clean grip, with the
    # rounds the budget leaves
    seen.clear()
    C.learn_chains(None, "ring", track, None, plan, scan[-1].result, scan[1:], 3,
                   settings=s, spent=2)
    assert seen == [(1.02 * s.learn_above[0], 12 - 2 - 2, None, "caps")]
    # without a budget (the point mass's settings) its own rounds
    seen.clear()
    C.learn_chains(None, "ring", track, None, plan, scan[-1].result, scan[1:], 3,
                   settings=dataclasses.replace(s, test_budget=None), spent=2)
    assert seen == [(1.02 * s.learn_above[0], s.learn_rounds, None, "caps")]


def test_budgeted_rounds():
    assert C.budgeted([5], 9) == [9]
    assert C.budgeted([5], 5) == [5]
    assert C.budgeted([5], 3) == [3]
    assert C.budgeted([5], -1) == [0]
    assert C.budgeted([12, 18, 18], 50) == [13, 19, 18]  # in turn
    assert C.budgeted([12, 18, 18], 40) == [10, 15, 15]  # in turn, the last first
    assert C.budgeted([], 7) == []
    for left in range(0, 30):
        out = C.budgeted([4, 6], left)
        assert sum(out) == left and min(out) >= 0


def test_a_knock_caps_below_the_plan_where_the_car_landed_faster(monkeypatch):
    """A car that lands from a crest has sped up in the air above its plan: the knock's cap
    is knock_step of the lower of the car's speed there and the plan's, so the next round's
    plan is slower there (dirt-2's hump in car1-trb1 landed at 13.7 m/s on a plan of 11.6,
    and a cap of knock_step x 13.7 never came down)."""
    a = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    track = Track("ring", np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)]),
                  np.full(200, 6.0), np.full(200, 6.0))
    knocked = _test(0.9, [(100, 0.3, 1.5)])
    knocked.result.telemetry["v_mps"][:] = 13.7  # faster than the plan everywhere
    caps = []

    def plan_line(track, vehicle, grip, margin_m=None, cap_mps=None, **k):
        caps.append(None if cap_mps is None else cap_mps.copy())
        return P.Plan(grip, track.xy.copy(), np.full(track.n, 11.6), 60.0, profile="caps",
                      model="car")

    def run_test(torcs, name, car, plan, laps, springs=2.0, note=""):
        return dataclasses.replace(knocked, plan=plan)

    monkeypatch.setattr(C, "plan_line", plan_line)
    monkeypatch.setattr(C, "run_test", run_test)
    car = type("Car", (), {"name": "car"})()
    C.learn_grip(None, "ring", track, car, 0.9, 3, rounds=2, settings=C.CAR_SETTINGS)
    assert caps[0] is None and caps[1] is not None
    capped = caps[1][np.isfinite(caps[1])]
    assert len(capped) > 0
    assert np.allclose(capped, C.CAR_SETTINGS.knock_step * 11.6)
