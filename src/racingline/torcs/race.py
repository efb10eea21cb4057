"""A race in TORCS: racingline's line for the car, calibrated by test laps, driven by racingline's
robot, against TORCS's own robots, each in a race of its own (nobody blocks anybody).

The line is mintime's on the exported track for the car with `margin_m` to spare on each side;
the robot follows its estimate's speed profile. Calibration (car.py) scales the car's grip (mu
and downforce together) to the largest value whose test laps stay clean: bisection between
`GRIP_RANGE`, 3 laps a test, clean = all laps, no damage, every corner of the car inside the
edges.
"""

from __future__ import annotations

import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..csvfile import write_table
from ..laptime import lap_time
from ..optimize import optimize
from ..track import Track
from ..vehicle import Vehicle
from .install import Torcs
from .run import RaceResult, run_race

ROBOTS = ("inferno", "berniw", "olethros", "bt")
SPACING_M = 3.0
MARGIN_M = 1.5
GRIP_RANGE = (0.8, 1.4)
CALIBRATION_STEPS = 6


@dataclass(frozen=True)
class Plan:
    """A line for the car at a grip factor: points, the estimate's speeds and lap time."""

    grip: float
    points: np.ndarray
    v_mps: np.ndarray
    estimate_s: float


@dataclass(frozen=True)
class Test:
    grip: float
    result: RaceResult
    clean: bool
    why: str


@dataclass
class RaceTable:
    track: str
    car: str
    laps: int
    grip: float | None
    racingline: RaceResult | None
    robots: dict[str, RaceResult] = field(default_factory=dict)
    estimate_s: float | None = None
    tests: list[Test] = field(default_factory=list)

    def rows(self) -> list[dict]:
        entries = ([("racingline", self.racingline)] if self.racingline else []) + \
            list(self.robots.items())
        best_robot = min((r.best_lap_s for r in self.robots.values() if r.best_lap_s),
                         default=None)
        out = []
        for name, r in entries:
            gap = None if (r.best_lap_s is None or best_robot is None) else \
                r.best_lap_s - best_robot
            out.append({"driver": name, "best_lap_s": r.best_lap_s, "laps": r.laps,
                        "damage": r.damage, "gap_to_best_robot_s": gap,
                        "top_speed_kmh": None if r.top_speed_mps is None
                        else r.top_speed_mps * 3.6})
        return out

    def to_json(self) -> dict:
        return {"track": self.track, "car": self.car, "laps": self.laps, "grip": self.grip,
                "estimate_s": self.estimate_s, "rows": self.rows(),
                "best_lap_s": {row["driver"]: row["best_lap_s"] for row in self.rows()},
                "calibration": [{"grip": t.grip, "best_lap_s": t.result.best_lap_s,
                                 "clean": t.clean, "why": t.why} for t in self.tests]}


def plan_line(track: Track, vehicle: Vehicle, grip: float, margin_m: float = MARGIN_M) -> Plan:
    """mintime's line for the car with its grip (mu and downforce) scaled by `grip`."""
    car = vehicle.replace(mu=vehicle.mu * grip,
                          downforce_coefficient=vehicle.downforce_coefficient * grip)
    res = optimize(track, car.replace(width_m=car.width_m + 2.0 * margin_m))
    est = lap_time(res.points, car, mu_scale=track.mu_scale)
    return Plan(grip, res.points, np.asarray(est.v_mps[:len(res.points)]), est.time_s)


def write_plan(path: Path, plan: Plan) -> None:
    write_table(path, {"x_m": plan.points[:, 0], "y_m": plan.points[:, 1],
                       "v_mps": plan.v_mps}, fmt="%.4f")


def judge(result: RaceResult, laps: int) -> tuple[bool, str]:
    """Clean: every lap completed, no damage, every corner of the car inside the edges."""
    if result.laps < laps:
        return False, f"{result.laps} of {laps} laps"
    if result.damage > 0:
        return False, f"damage {result.damage:.0f}"
    tele = result.telemetry
    if tele is not None and "edge_min_m" in tele:
        worst = float(np.min(tele["edge_min_m"]))
        if worst < 0.0:
            return False, f"{-worst:.2f} m beyond an edge"
    return True, "clean"


def drive_plan(torcs: Torcs, name: str, car: str, plan: Plan, laps: int) -> RaceResult:
    with tempfile.TemporaryDirectory(prefix="racingline-line-") as tmp:
        path = Path(tmp) / "line.csv"
        write_plan(path, plan)
        return run_race(torcs, name, "racingline", car, laps=laps, line_csv=path)


def calibrate(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
              steps: int = CALIBRATION_STEPS, callback=None
              ) -> tuple[Plan, RaceResult, list[Test]]:
    """The grip factor whose line laps fastest and clean: from the low end of GRIP_RANGE
    (lowered further while not clean), bisection towards the high end; every test is a race
    of `laps` laps from a standing start."""
    tests: list[Test] = []
    best: tuple[Plan, RaceResult] | None = None

    def trial(grip: float) -> bool:
        nonlocal best
        plan = plan_line(track, vehicle, grip)
        res = drive_plan(torcs, name, vehicle.name, plan, laps)
        ok, why = judge(res, laps)
        tests.append(Test(grip, res, ok, why))
        if callback is not None:
            callback(tests[-1])
        if ok and (best is None or (res.best_lap_s or 1e9) < (best[1].best_lap_s or 1e9)):
            best = (plan, res)
        return ok

    lo, hi = GRIP_RANGE
    for _ in range(4):
        if trial(lo):
            break
        hi, lo = lo, lo * 0.85
    else:
        assert tests
        last = tests[-1]
        return plan_line(track, vehicle, last.grip), last.result, tests
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if trial(mid):
            lo = mid
        else:
            hi = mid
    assert best is not None
    return best[0], best[1], tests


def race(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
         vs: tuple[str, ...] = ROBOTS, grip: float | None = None, callback=None) -> RaceTable:
    """Race racingline's robot (calibrated unless `grip` is given) and each robot in `vs`."""
    track = track.resample(SPACING_M)
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {r: pool.submit(run_race, torcs, name, r, vehicle.name, laps) for r in vs}
        if grip is None:
            plan, own, tests = calibrate(torcs, name, track, vehicle, laps, callback=callback)
        else:
            plan = plan_line(track, vehicle, grip)
            own = drive_plan(torcs, name, vehicle.name, plan, laps)
            ok, why = judge(own, laps)
            tests = [Test(grip, own, ok, why)]
        robots = {r: f.result() for r, f in futures.items()}
    return RaceTable(name, vehicle.name, laps, plan.grip, own, robots, plan.estimate_s, tests)
