"""A race in TORCS: racingline's line for the car, calibrated by test laps, driven by racingline's
robot, against TORCS's own robots, each in a race of its own (nobody blocks anybody).

The line is mintime's on the exported track for the car with a margin (MARGINS_M) to spare on
each side; the robot follows its estimate's speed profile (PROFILES: flat, or over the track's
heights with the road's vertical curvature in the grip, with or without the caps on crests and
in dips, `elevation`; the calibration tries each). The car's wings are set to
`choose_wings`'s (raced against the car's own, `test_wings`) unless `race(wings=...)` names
angles or the car's own (None); its power and drag are the XML's (`identify` fits them to a
test race). Calibration, by test races of `laps` laps from a standing start, judged clean
when every lap is completed with no damage and every corner of the car inside the edges:

1. a global grip factor (mu and downforce together) scanned over GRIP_SCAN (lower while no
   test is clean), each with two margins, in two car setups (SETUPS: the car's springs and
   stiffer ones, which keep a suspension from bottoming out at speed or on a bump, for some
   ground effect) and with each of the PROFILES: the car's clean and unclean
   grips interleave near its limit (a crash is chaotic), so a bisection would stop at the
   first unclean one;
2. a grip map learnt from above the best clean factor (`learn_grip`): where a test came near an
   edge or off its line, the grip of the stretch before the spot is lowered; where it was
   knocked on its line (a dip, a bump, a landing), its speed there is capped; the line is
   planned again; a clean round raises the global factor. Where the best clean factor is
   low (a bumpy track), also from LEARN_HIGH over the road's heights.

The fastest clean test is racingline's race (the races are deterministic).
"""

from __future__ import annotations

import dataclasses
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..csvfile import write_table
from ..errors import InputError
from ..laptime import lap_time
from ..optimize import optimize
from ..track import Track
from ..vehicle import Vehicle
from .car import SPRING_FACTOR, Identified, identify_power_drag, race_setup, torcs_car, wing_ranges
from .elevation import road_profile, road_slope
from .install import Torcs
from .run import RaceResult, run_race

ROBOTS = ("inferno", "berniw", "olethros", "bt")
SPACING_M = 3.0
MARGIN_M = 1.5
MARGINS_M = (1.0, MARGIN_M)  # the scan's margins on each side of the car
GRIP_SCAN = (0.76, 0.82, 0.88, 0.94, 1.00, 1.06)
GRIP_LOWER = 0.9  # while no test of the scan is clean: the next grip below
SETUPS = (1.0, SPRING_FACTOR)  # the scan's car setups: the car's springs, and stiffer
EDGE_SPARE_M = 0.3  # a test lap's corner of the car nearer an edge than this is trouble
LATERAL_LIMIT_M = 1.2  # and so is the car further than this from its line
LEARN_ROUNDS = 12
LEARN_STEP = 0.93
LEARN_RAISE = 1.04
LEARN_BEFORE_M = 120.0
LEARN_AFTER_M = 30.0
LEARN_ABOVE = (1.04, 1.12)  # two learning chains start this much above the best clean grip
LEARN_HIGH = (0.88, 0.94)  # and, where that grip is below these, two more from them over the
LEARN_HIGH_ROUNDS = 18  # road's heights without the global caps (the knock caps learnt
# instead), with more rounds: a bumpy track (ole-road-1) is clean at a low global grip only,
# where the grip map would make the car clean at a high one
PROFILES = ("flat", "road", "caps")  # the plan's speeds: flat, over the road's heights,
# and over them capped on crests and in dips (`elevation.road_profile`)
KNOCK_LATERAL_M = 0.6  # a knock with the car nearer its line than this came from the road,
KNOCK_STEP = 0.93  # and the speed there is capped to this share of the knock's
KNOCK_AROUND_M = 9.0  # over this much before and after the spot
IDENTIFY_GRIP = 0.85  # the grip factor of the test race power and drag are identified from
IDENTIFY_RANGE = (0.5, 1.2)  # kept only within these shares of the derived power
WING_GRIP = 0.9  # the wings are chosen by the point mass at this grip factor,
WING_SCALES = tuple(np.round(np.arange(0.4, 2.51, 0.15), 2))  # wings' downforce scaled,
WING_GAIN = 0.003  # and kept only if they gain this share of the lap on the car's own
WING_TEST_GRIPS = (0.88, 0.94)  # and then against the car's own in test races at these grips


@dataclass(frozen=True)
class Plan:
    """A line for the car at a grip factor: points, the estimate's speeds and lap time."""

    grip: float
    points: np.ndarray
    v_mps: np.ndarray
    estimate_s: float
    margin_m: float = MARGIN_M
    wings_deg: tuple[float, float] | None = None  # the setup's wing angles (None: the car's)
    profile: str = "flat"  # of PROFILES
    cap_mps: np.ndarray | None = None  # the learnt speed caps at the track's vertices


@dataclass(frozen=True)
class Test:
    grip: float
    result: RaceResult
    clean: bool
    why: str
    springs: float = SPRING_FACTOR  # the car setup's spring factor (`car.race_setup`)
    margin_m: float = MARGIN_M  # the line's margin on each side of the car
    wings_deg: tuple[float, float] | None = None  # the setup's wing angles (None: the car's)
    profile: str = "flat"  # the plan's speed profile, of PROFILES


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
    springs: float = SPRING_FACTOR
    margin_m: float = MARGIN_M
    wings_deg: tuple[float, float] | None = None
    profile: str = "flat"
    identified: Identified | None = None  # the power and drag the plans used (`identify`)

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
                "spring_factor": self.springs, "estimate_s": self.estimate_s,
                "rows": self.rows(),
                "best_lap_s": {row["driver"]: row["best_lap_s"] for row in self.rows()},
                "margin_m": self.margin_m,
                "wings_deg": None if self.wings_deg is None else list(self.wings_deg),
                "profile": self.profile, "crest_caps": self.profile == "caps",
                "identified": None if self.identified is None else
                {"power_kw": self.identified.power_kw,
                 "drag_n_per_v2": self.identified.drag_n_per_v2,
                 "samples": self.identified.samples},
                "calibration": [{"grip": t.grip, "spring_factor": t.springs,
                                 "margin_m": t.margin_m, "profile": t.profile,
                                 "wings_deg": None if t.wings_deg is None
                                 else list(t.wings_deg),
                                 "best_lap_s": t.result.best_lap_s, "clean": t.clean,
                                 "why": t.why} for t in self.tests]}


def at_grip(vehicle: Vehicle, grip: float) -> Vehicle:
    """The vehicle with its mu and downforce scaled by the grip factor `grip`."""
    return vehicle.replace(mu=vehicle.mu * grip,
                           downforce_coefficient=vehicle.downforce_coefficient * grip)


def plan_line(track: Track, vehicle: Vehicle, grip: float, margin_m: float | None = None,
              local: np.ndarray | None = None, z_m: np.ndarray | None = None,
              wings_deg: tuple[float, float] | None = None, profile: str = "caps",
              cap_mps: np.ndarray | None = None) -> Plan:
    """mintime's line for the car with its grip (mu and downforce) scaled by `grip`, and by
    `local` at each vertex (the grip map learnt from test laps; None: 1 everywhere); with the
    track's heights `z_m` at its vertices, the speeds follow `profile` (of PROFILES,
    `road_plan`); `cap_mps` caps them further at the track's vertices (learnt).
    `wings_deg` names the setup's wings `vehicle` was made with (`car.torcs_car`)."""
    car = at_grip(vehicle, grip)
    margin_m = MARGIN_M if margin_m is None else margin_m
    if local is not None:
        base = track.mu_scale if track.mu_scale is not None else np.ones(track.n)
        track = Track(track.name, track.xy, track.width_right_m, track.width_left_m,
                      base * local, track.closed, track.source)
    res = optimize(track, car.replace(width_m=car.width_m + 2.0 * margin_m))
    est = lap_time(res.points, car, mu_scale=track.mu_scale)
    plan = Plan(grip, res.points, np.asarray(est.v_mps[:len(res.points)]), est.time_s,
                margin_m, wings_deg)
    if z_m is None or profile == "flat":
        if cap_mps is None:
            return plan
        z_m, profile = np.zeros(track.n), "flat"  # the flat profile, capped
    return road_plan(plan, track, vehicle, z_m, profile, cap_mps)


def road_plan(plan: Plan, track: Track, vehicle: Vehicle, z_m: np.ndarray,
              profile: str = "caps", cap_mps: np.ndarray | None = None) -> Plan:
    """`plan`'s line (on `track` for `vehicle`) with the speed profile over the heights `z_m`
    at the track's vertices (the line's point i is the offset of vertex i): the road's
    vertical curvature in the grip and, for the profile "caps", the crests' and dips' caps
    (`elevation.road_profile`); `cap_mps` caps the speeds further."""
    v, time_s = road_profile(plan.points, z_m, at_grip(vehicle, plan.grip), track.mu_scale,
                             profile == "caps", cap_mps=cap_mps)
    return dataclasses.replace(plan, v_mps=v, estimate_s=time_s, profile=profile,
                               cap_mps=cap_mps)


def resample_heights(track: Track, z_m: np.ndarray, resampled: Track) -> np.ndarray:
    """The heights `z_m` at `track`'s vertices carried to `resampled`'s (`Track.resample`
    keeps the loop's start and spaces its vertices evenly along it)."""
    s = resampled.s_m / resampled.length_m * track.length_m
    return np.interp(s, track.s_m, np.asarray(z_m, dtype=np.float64), period=track.length_m)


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


def drive_plan(torcs: Torcs, name: str, car: str, plan: Plan, laps: int,
               springs: float = SPRING_FACTOR) -> RaceResult:
    """racingline's robot on `plan` in racingline's car setup (`car.race_setup`: the springs
    `springs` times the car's)."""
    with tempfile.TemporaryDirectory(prefix="racingline-line-") as tmp:
        path = Path(tmp) / "line.csv"
        write_plan(path, plan)
        setup = Path(tmp) / "setup.xml"
        setup.write_text(race_setup(torcs.datadir, car, springs, plan.wings_deg))
        # a car stuck off the track gives up after three times the plan's laps and a minute
        limit = 3.0 * laps * plan.estimate_s + 60.0
        return run_race(torcs, name, "racingline", car, laps=laps, line_csv=path,
                        env={"RACINGLINE_MAX_TIME_S": f"{limit:.0f}",
                             "RACINGLINE_SETUP": str(setup)})


def run_test(torcs: Torcs, name: str, car: str, plan: Plan, laps: int,
              springs: float = SPRING_FACTOR, note: str = "") -> Test:
    """A test race of `plan` (`drive_plan`), judged (`judge`; `note` added to why)."""
    res = drive_plan(torcs, name, car, plan, laps, springs)
    ok, why = judge(res, laps)
    return Test(plan.grip, res, ok, why + note, springs, plan.margin_m, plan.wings_deg,
                plan.profile)


def calibrate(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
              grips: tuple[float, ...] = GRIP_SCAN, setups: tuple[float, ...] = SETUPS,
              margins_m: tuple[float, ...] = MARGINS_M, z_m: np.ndarray | None = None,
              wings_deg: tuple[float, float] | None = None, callback=None
              ) -> tuple[Plan, RaceResult, list[Test]]:
    """The grip factor, line margin, car setup (spring factor, `car.race_setup`) and speed
    profile whose line laps fastest and clean, of `grips` x `margins_m` x `setups` x (with
    the track's heights `z_m`) the PROFILES where each changes the plan (and below the lowest
    grip, by GRIP_LOWER, while none is clean, four times at most); every test is a race of
    `laps` laps from a standing start, two side by side. `chosen_springs(tests, result)`
    tells the setup of the returned result, the plan its profile."""
    tests: list[Test] = []

    def trial(job: tuple[Plan, float]) -> tuple[Plan, RaceResult, Test]:
        plan, springs = job
        test = run_test(torcs, name, vehicle.name, plan, laps, springs)
        return plan, test.result, test

    def run(batch: list[float]) -> list[tuple[Plan, RaceResult, Test]]:
        plans = []  # planned first, then raced
        for grip in batch:
            for margin in margins_m:
                flat = plan_line(track, vehicle, grip, margin, wings_deg=wings_deg)
                plans.append(flat)
                if z_m is None:
                    continue
                # over the road's heights, and capped on crests and dips, where each tells
                road = road_plan(flat, track, vehicle, z_m, "road")
                capped = road_plan(flat, track, vehicle, z_m, "caps")
                if abs(road.estimate_s - flat.estimate_s) > 1e-6 * flat.estimate_s:
                    plans.append(road)
                if capped.estimate_s > road.estimate_s * (1.0 + 1e-6):
                    plans.append(capped)
        jobs = [(plan, springs) for plan in plans for springs in setups]
        with ThreadPoolExecutor(max_workers=2) as pool:
            out = list(pool.map(trial, jobs))
        for _, _, test in out:
            tests.append(test)
            if callback is not None:
                callback(test)
        return out

    done = run(list(grips))
    low = min(grips)
    for _ in range(4):
        if any(t.clean for _, _, t in done):
            break
        low *= GRIP_LOWER
        done += run([low])
    clean = [(p, r) for p, r, t in done if t.clean]
    if not clean:
        plan, res, _ = done[-1]
        return plan, res, tests
    plan, res = min(clean, key=lambda pr: pr[1].best_lap_s or 1e9)
    return plan, res, tests


def chosen_springs(tests: list[Test], result: RaceResult) -> float:
    """The spring factor of the test that gave `result`."""
    return next((t.springs for t in tests if t.result is result), SPRING_FACTOR)


def trouble_spots(result: RaceResult, track: Track, edge_m: float = EDGE_SPARE_M,
                  lateral_m: float = LATERAL_LIMIT_M
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the telemetry, the track stations where the car came within `edge_m` of an edge,
    more than `lateral_m` off its line or was knocked away from it (the first such sample of
    each episode); and those where it was knocked on its line (within KNOCK_LATERAL_M, inside
    the edges: the road's doing, a dip, a bump or a landing), with its speed there (m/s)."""
    none = np.zeros(0, dtype=int)
    tele = result.telemetry
    if tele is None:
        return none, none, np.zeros(0)
    from scipy.spatial import cKDTree

    late = tele["t_s"] > 3.0  # not the grid and the first metres from it
    hit = np.concatenate([[False], np.diff(tele["damage"]) > 0]) & late
    on_line = (np.abs(tele["lateral_error_m"]) < KNOCK_LATERAL_M) & (tele["edge_m"] > 0.0)
    knocks = np.flatnonzero(hit & on_line)
    bad = (tele["edge_m"] < edge_m) | (np.abs(tele["lateral_error_m"]) > lateral_m) | hit
    bad &= late & ~(hit & on_line)
    starts = np.flatnonzero(bad & ~np.concatenate([[False], bad[:-1]]))
    tree = cKDTree(track.xy)

    def stations(k: np.ndarray) -> np.ndarray:
        if len(k) == 0:
            return none
        return tree.query(np.column_stack([tele["x_m"][k], tele["y_m"][k]]))[1]

    return np.unique(stations(starts)), stations(knocks), tele["v_mps"][knocks]


def learn_grip(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, grip: float,
               laps: int = 3, rounds: int = LEARN_ROUNDS, springs: float = SPRING_FACTOR,
               margin_m: float = MARGIN_M, z_m: np.ndarray | None = None,
               wings_deg: tuple[float, float] | None = None, profile: str = "caps",
               callback=None) -> tuple[Plan, RaceResult, list[Test]]:
    """A grip map and speed caps learnt by test laps from the global `grip` (`trouble_spots`):
    where the car came near an edge or off its line, the grip is lowered by LEARN_STEP over
    the LEARN_BEFORE_M before the spot (the braking and turn-in that led there) to
    LEARN_AFTER_M after it; where it was knocked on its line, the speed is capped to
    KNOCK_STEP of the knock's over KNOCK_AROUND_M either side (a lower grip would not slow
    it on a straight); a run with no such spot raises the global grip by LEARN_RAISE; each
    round plans the line again. The fastest clean run wins."""
    local = np.ones(track.n)
    cap = np.full(track.n, np.inf)
    s = track.s_m
    length = track.length_m
    tests: list[Test] = []
    best: tuple[Plan, RaceResult] | None = None
    for _ in range(rounds):
        plan = plan_line(track, vehicle, grip, margin_m, local=local, z_m=z_m,
                         wings_deg=wings_deg, profile=profile,
                         cap_mps=cap if np.isfinite(cap).any() else None)
        test = run_test(torcs, name, vehicle.name, plan, laps, springs,
                         f" (grip map, min {local.min():.2f}, {np.isfinite(cap).sum()} capped)")
        res, ok = test.result, test.clean
        tests.append(test)
        if callback is not None:
            callback(tests[-1])
        if ok and (best is None or (res.best_lap_s or 1e9) < (best[1].best_lap_s or 1e9)):
            best = (plan, res)
        spots, knocks, v_knock = trouble_spots(res, track)
        if len(spots) == 0 and len(knocks) == 0:  # clean with room: ask for more everywhere
            grip *= LEARN_RAISE
            continue
        window = np.zeros(track.n, dtype=bool)
        for k in spots:
            ahead = (s - s[k]) % length
            window |= (ahead <= LEARN_AFTER_M) | (ahead >= length - LEARN_BEFORE_M)
        local[window] *= LEARN_STEP
        for k, v in zip(knocks, v_knock, strict=True):
            ahead = (s - s[k]) % length
            near = (ahead <= KNOCK_AROUND_M) | (ahead >= length - KNOCK_AROUND_M)
            cap[near] = np.minimum(cap[near], KNOCK_STEP * v)
    if best is None:
        return plan, res, tests
    return best[0], best[1], tests


def identify(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
             z_m: np.ndarray | None = None, wings_deg: tuple[float, float] | None = None
             ) -> tuple[Vehicle, Identified | None]:
    """`vehicle` with the power and drag identified (`car.identify_power_drag`) from the
    full-throttle telemetry of a test race on its line at IDENTIFY_GRIP, the road's slope
    from the heights `z_m` at the track's vertices taken out; as given (and None) where too
    few samples qualify or the power is not within IDENTIFY_RANGE of the car's. TORCS's car
    accelerates less than its peak power says (it shifts through the revs): car1-trb1 fits
    at 300-343 kW over g-track-1, forza, e-track-4 and aalborg against the derived 372."""
    plan = plan_line(track, vehicle, IDENTIFY_GRIP, wings_deg=wings_deg)
    res = drive_plan(torcs, name, vehicle.name, plan, laps)
    ident = fit_power_drag(res, track, vehicle, z_m)
    return (vehicle, None) if ident is None else (ident.vehicle(vehicle), ident)


def fit_power_drag(result: RaceResult, track: Track, vehicle: Vehicle,
                   z_m: np.ndarray | None = None) -> Identified | None:
    """`car.identify_power_drag` on a race's telemetry, with the road's slope at each sample
    from the heights `z_m` at `track`'s vertices; None where too few samples qualify or the
    power is not within IDENTIFY_RANGE of `vehicle`'s (a fit too far from the car to trust)."""
    tele = result.telemetry
    if tele is None:
        return None
    slope = None
    if z_m is not None:
        from scipy.spatial import cKDTree

        at = cKDTree(track.xy).query(np.column_stack([tele["x_m"], tele["y_m"]]))[1]
        slope = road_slope(track.s_m, z_m, track.length_m)[at]
    ident = identify_power_drag(tele, vehicle, slope=slope)
    if ident is None or not (IDENTIFY_RANGE[0] <= ident.power_kw / vehicle.power_kw
                             <= IDENTIFY_RANGE[1]):
        return None
    return ident


def choose_wings(torcs: Torcs, track: Track, car: str, grip: float = WING_GRIP,
                 z_m: np.ndarray | None = None) -> tuple[float, float] | None:
    """The wing angles (front, rear; deg) whose point mass laps `track` fastest, of TORCS car
    `car`'s wings with their downforce scaled together by each of WING_SCALES (the car's
    front/rear balance kept: the point mass does not see it) and within their ranges; on the
    line planned with the car's own wings, at `grip`. None where the car's wings are fixed or
    no angle gains WING_GAIN of the lap."""
    ranges = wing_ranges(torcs.datadir, car)
    if all(lo == hi for lo, _, hi in ranges) or all(val == 0 for _, val, _ in ranges):
        return None
    base = torcs_car(torcs.datadir, car).vehicle
    line = plan_line(track, base, grip).points  # the caps change speeds, not the line

    def estimate(wings: tuple[float, float] | None) -> float:
        v = at_grip(torcs_car(torcs.datadir, car, wings).vehicle, grip)
        if z_m is None:
            return lap_time(line, v, mu_scale=track.mu_scale).time_s
        return road_profile(line, z_m, v, track.mu_scale)[1]

    own = estimate(None)
    grid = []
    for f in WING_SCALES:
        sines = [f * np.sin(np.radians(val)) for _, val, _ in ranges]
        if max(sines) >= 1.0:
            continue
        wings = tuple(round(float(np.degrees(np.arcsin(x))), 1) for x in sines)
        if all(lo - 1e-9 <= w <= hi + 1e-9 for w, (lo, _, hi) in zip(wings, ranges,
                                                                    strict=True)):
            grid.append(wings)
    if not grid:
        return None
    times = [estimate(w) for w in grid]
    k = int(np.argmin(times))
    return grid[k] if times[k] < own * (1.0 - WING_GAIN) else None


def test_wings(torcs: Torcs, name: str, track: Track, car: str, wings: tuple[float, float],
               laps: int = 3, grips: tuple[float, ...] = WING_TEST_GRIPS) -> tuple[
                   tuple[float, float] | None, list[Test]]:
    """`wings` (the point mass's choice, `choose_wings`) or the car's own (None): the own
    where a test race with them, on the flat plan at `grips`, laps clean and faster than any
    lap with `wings`, clean or not (two races side by side). The point mass sees no cornering
    drag: on car1-ow1's e-track-4, fast sweepers at full throttle, the own wings (13/10) lap
    1 s faster than its choice (17/13)."""
    jobs = [(w, g) for w in (wings, None) for g in grips]

    def trial(job: tuple[tuple[float, float] | None, float]) -> Test:
        w, grip = job
        plan = plan_line(track, torcs_car(torcs.datadir, car, w).vehicle, grip, wings_deg=w)
        return run_test(torcs, name, car, plan, laps)

    with ThreadPoolExecutor(max_workers=2) as pool:
        tests = list(pool.map(trial, jobs))
    chosen = [t.result.best_lap_s for t in tests if t.wings_deg is not None
              and t.result.best_lap_s]
    own = [t.result.best_lap_s for t in tests if t.wings_deg is None and t.clean
           and t.result.best_lap_s]
    if own and min(own) < min(chosen, default=np.inf):
        return None, tests
    return wings, tests


def race(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
         vs: tuple[str, ...] = ROBOTS, grip: float | None = None,
         heights: np.ndarray | None = None, wings: str | tuple[float, float] | None = "best",
         power: str = "derived", callback=None) -> RaceTable:
    """Race racingline's robot (calibrated unless `grip` is given) and each robot in `vs`;
    `heights` (m, at `track`'s vertices: `tracks.track_heights`): the calibration also
    tries the plans over the road's heights, without and with the caps on crests and in
    dips (PROFILES; with a given `grip`, it is "caps");
    `wings`: the setup's wing angles (front, rear; deg), "best" for `choose_wings`'s (when
    calibrating: raced against the car's own, `test_wings`), None for the car's (`vehicle`
    is then the car's point mass as given); `power`: "derived" plans with `vehicle`'s power
    and drag, "identify" with those `identify` finds (when calibrating: in a full bench at
    1af8ac0 it lost e-track-4 and g-track-3 in car1-trb1, won with the derived figures)."""
    if power not in ("identify", "derived"):
        raise InputError(f"power: '{power}' is neither 'identify' nor 'derived'")
    resampled = track.resample(SPACING_M)
    z_m = None if heights is None else resample_heights(track, heights, resampled)
    track = resampled
    wing_tests: list[Test] = []
    wings_deg = choose_wings(torcs, track, vehicle.name, z_m=z_m) if wings == "best" else wings
    if wings == "best" and wings_deg is not None and grip is None:
        wings_deg, wing_tests = test_wings(torcs, name, track, vehicle.name, wings_deg, laps)
        if callback is not None:
            for test in wing_tests:
                callback(test)
    if wings_deg is not None:
        vehicle = torcs_car(torcs.datadir, vehicle.name, wings_deg).vehicle
    ident = None
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {r: pool.submit(run_race, torcs, name, r, vehicle.name, laps) for r in vs}
        if grip is None and power == "identify":
            vehicle, ident = identify(torcs, name, track, vehicle, laps, z_m, wings_deg)
        if grip is None:
            plan, own, tests = calibrate(torcs, name, track, vehicle, laps, z_m=z_m,
                                         wings_deg=wings_deg, callback=callback)
            # learn grip maps from above the best clean global grip: two chains side by side
            springs, margin = chosen_springs(tests, own), plan.margin_m
            clean = [t.grip for t in tests if t.clean and t.springs == springs
                     and t.margin_m == margin and t.profile == plan.profile]
            top = max(clean) if clean else plan.grip
            jobs = [(top * f, plan.profile, LEARN_ROUNDS) for f in LEARN_ABOVE]
            if top < min(LEARN_HIGH):
                high = "road" if z_m is not None else plan.profile
                jobs += [(g, high, LEARN_HIGH_ROUNDS) for g in LEARN_HIGH]
            with ThreadPoolExecutor(max_workers=2) as learners:
                chains = list(learners.map(
                    lambda job: learn_grip(torcs, name, track, vehicle, job[0], laps,
                                           rounds=job[2], springs=springs, margin_m=margin,
                                           z_m=z_m, wings_deg=wings_deg, profile=job[1],
                                           callback=callback),
                    jobs))
            for plan2, own2, tests2 in chains:
                tests += tests2
                clean1, clean2 = judge(own, laps)[0], judge(own2, laps)[0]
                faster = (own2.best_lap_s or 1e9) < (own.best_lap_s or 1e9)
                if clean2 and (faster or not clean1):
                    plan, own = plan2, own2
            tests = wing_tests + tests
        else:
            springs = SPRING_FACTOR
            plan = plan_line(track, vehicle, grip, z_m=z_m, wings_deg=wings_deg)
            own = drive_plan(torcs, name, vehicle.name, plan, laps)
            ok, why = judge(own, laps)
            tests = [Test(grip, own, ok, why, wings_deg=wings_deg, profile=plan.profile)]
        robots = {r: f.result() for r, f in futures.items()}
    return RaceTable(name, vehicle.name, laps, plan.grip, own, robots, plan.estimate_s, tests,
                     chosen_springs(tests, own) if grip is None else springs, plan.margin_m,
                     wings_deg, plan.profile, ident)
