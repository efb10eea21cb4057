"""A race in TORCS: racingline's line for the car, calibrated by test laps (`calibration`),
driven by racingline's robot, against TORCS's own robots, each in a race of its own (nobody
blocks anybody).

The line is mintime's on the exported track's 3-D road (its heights and banking) for the car
with a margin to spare on each side (`plan`), under the lap-time model `race(model=...)` (the
car's own by default, from the TORCS car's `[dynamics]`; "point-mass" plans and calibrates as
before it); the robot follows its estimate's speed profile (on the centre's road, or over the
road under the line with its banking, slope and vertical curvature, with or without the caps on
crests and in dips; the calibration tries those its settings name). The car's wings are set to
`calibration.choose_wings`'s (raced against the car's own, `calibration.test_wings`) unless
`race(wings=...)` names angles or the car's own (None); its power and drag are the XML's
(`calibration.identify` fits them to a test race). Without a given grip factor, the
calibration's scan (`calibration.calibrate`) and learning chains (`calibration.learn_chains`)
choose the plan: the fastest clean test is racingline's race (the races are deterministic; with
the car model, the fastest of those the car follows, `calibration.preference`).
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..track import Track
from ..vehicle import Vehicle
from .calibration import (
    CAR_SETTINGS,
    DEFAULT_SETTINGS,
    CalibrationSettings,
    Progress,
    calibrate,
    choose_wings,
    chosen_springs,
    identify,
    learn_chains,
    test_wings,
)
from .car import SPRING_FACTOR, Identified, torcs_car
from .field import field_entries, grid_slot, robotdef_copies
from .install import Torcs
from .plan import (
    MARGIN_M,
    SPACING_M,
    Plan,
    Test,
    check_model,
    drive_field,
    drive_plan,
    judge,
    plan_line,
    resample_heights,
    with_pass_lines,
)
from .run import MAX_RACINGLINE, FieldResult, RaceResult, robot_index, run_race

ROBOTS = ("inferno", "berniw", "olethros", "bt")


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
    model: str = "car"  # the lap-time model of the plans (`laptime.MODELS`)
    plan: Plan | None = field(default=None, repr=False)  # the plan racingline's race drove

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

    def text(self) -> str:
        """The table as the command prints it: how racingline's line was made, then one row
        per driver."""
        wings = "the car's" if self.wings_deg is None else "{:g}/{:g} deg".format(*self.wings_deg)
        head = (f"{self.track} / {self.car}, {self.laps} laps from a standing start; "
                f"racingline's line ({self.model} model) at grip x{self.grip:.3f} (estimate "
                f"{self.estimate_s:.3f} s, {len(self.tests)} test "
                f"race{'' if len(self.tests) == 1 else 's'}),"
                f" springs x{self.springs:g}, wings {wings}, speed profile {self.profile}"
                + ("" if self.identified is None else
                   f", power {self.identified.power_kw:.0f} kW identified"))
        lines = [head, f"{'driver':12s} {'best_lap_s':>10s} {'gap_s':>8s} {'laps':>4s} "
                       f"{'damage':>6s}"]
        for row in self.rows():
            best = "-" if row["best_lap_s"] is None else f"{row['best_lap_s']:.3f}"
            gap = "-" if row["gap_to_best_robot_s"] is None else \
                f"{row['gap_to_best_robot_s']:+.3f}"
            lines.append(f"{row['driver']:12s} {best:>10s} {gap:>8s} {row['laps']:4d} "
                         f"{row['damage']:6.0f}")
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {"track": self.track, "car": self.car, "laps": self.laps, "model": self.model,
                "grip": self.grip,
                "spring_factor": self.springs, "estimate_s": self.estimate_s,
                "test_races": len(self.tests), "rows": self.rows(),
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
                                 "estimate_s": t.estimate_s,
                                 "best_lap_s": t.result.best_lap_s, "clean": t.clean,
                                 "why": t.why} for t in self.tests]}


def parse_wings(text: str) -> str | tuple[float, float] | None:
    """`race`'s `wings` from text: 'car' (None), 'best', or FRONT/REAR in degrees."""
    if text in ("car", "best"):
        return None if text == "car" else "best"
    try:
        wings = tuple(float(p) for p in text.split("/"))
    except ValueError:
        wings = ()
    if len(wings) != 2 or not all(math.isfinite(w) and 0.0 <= w < 90.0 for w in wings):
        raise InputError(f"--wings-deg: expected car, best or FRONT/REAR in degrees "
                         f"(0 to 90), got '{text}'")
    return wings


def parse_teammates(text: str) -> tuple:
    """`field_race`'s `teammates` from `--teammates`: comma-separated wings (`parse_wings`),
    one racingline car each, at most MAX_RACINGLINE - 1."""
    items = [p.strip() for p in text.split(",")]
    if not all(items):
        raise InputError(f"--teammates: expected WINGS,... (car, best or FRONT/REAR each), "
                         f"got '{text}'")
    if len(items) > MAX_RACINGLINE - 1:
        raise InputError(f"--teammates: at most {MAX_RACINGLINE - 1} more racingline cars, "
                         f"got {len(items)}")
    try:
        return tuple(parse_wings(p) for p in items)
    except InputError as err:
        raise InputError(f"--teammates: {str(err).removeprefix('--wings-deg: ')}") from None


def race(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
         vs: tuple[str, ...] = ROBOTS, grip: float | None = None,
         heights: np.ndarray | None = None, wings: str | tuple[float, float] | None = "best",
         power: str = "derived", settings: CalibrationSettings | None = None,
         callback: Progress | None = None, model: str | None = None) -> RaceTable:
    """Race racingline's robot (calibrated unless `grip` is given) and each robot in `vs`;
    `heights` (m, at `track`'s vertices: `tracks.track_heights`): the calibration also
    tries the plans over the road's heights, without and with the caps on crests and in
    dips (`plan.PROFILES`; with a given `grip`, it is "caps");
    `wings`: the setup's wing angles (front, rear; deg), "best" for `choose_wings`'s (when
    calibrating: raced against the car's own, `test_wings`), None for the car's (`vehicle`
    is then the car's point mass as given); `power`: "derived" plans with `vehicle`'s power
    and drag, "identify" with those `identify` finds (when calibrating: in a full bench at
    1af8ac0 it lost e-track-4 and g-track-3 in car1-trb1, won with the derived figures);
    `settings`: the calibration's figures (`calibration.CalibrationSettings`; None: the
    model's, CAR_SETTINGS or DEFAULT_SETTINGS); `callback` is told each test race as it is
    judged; `model`: the plans' lap-time model, "car" (the car's own from `vehicle`'s
    `[dynamics]`) or "point-mass" (None: the settings', else "car"); it replaces the given
    settings' own."""
    if model is None:
        model = "car" if settings is None else settings.model
    check_model(model)
    if settings is None:
        settings = CAR_SETTINGS if model == "car" else DEFAULT_SETTINGS
    elif settings.model != model:
        settings = dataclasses.replace(settings, model=model)
    if power not in ("identify", "derived"):
        raise InputError(f"power: '{power}' is neither 'identify' nor 'derived'")
    for robot in vs:
        robot_index(torcs.datadir, robot, vehicle.name)  # an unknown robot or car: now
    resampled = track.resample(SPACING_M)
    z_m = None if heights is None else resample_heights(track, heights, resampled)
    track = resampled
    wing_tests: list[Test] = []
    wings_deg = choose_wings(torcs, track, vehicle.name, z_m=z_m, settings=settings) \
        if wings == "best" else wings
    if wings == "best" and wings_deg is not None and grip is None:
        wings_deg, wing_tests = test_wings(torcs, name, track, vehicle.name, wings_deg, laps,
                                           settings)
        if callback is not None:
            for test in wing_tests:
                callback(test)
    if wings_deg is not None:
        vehicle = torcs_car(torcs.datadir, vehicle.name, wings_deg).vehicle
    ident = None
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {r: pool.submit(run_race, torcs, name, r, vehicle.name, laps) for r in vs}
        if grip is None and power == "identify":
            vehicle, ident = identify(torcs, name, track, vehicle, laps, z_m, wings_deg,
                                      settings)
        if grip is None:
            plan, own, tests = calibrate(torcs, name, track, vehicle, laps, z_m=z_m,
                                         wings_deg=wings_deg, settings=settings,
                                         callback=callback)
            # learn grip maps from above the best clean global grip: two chains side by side
            plan, own, tests = learn_chains(torcs, name, track, vehicle, plan, own, tests,
                                            laps, z_m, wings_deg, settings, callback,
                                            spent=len(wing_tests))
            tests = wing_tests + tests
        else:
            springs = SPRING_FACTOR
            plan = plan_line(track, vehicle, grip, z_m=z_m, wings_deg=wings_deg, model=model)
            own = drive_plan(torcs, name, vehicle.name, plan, laps)
            ok, why = judge(own, laps)
            tests = [Test(grip, own, ok, why, wings_deg=wings_deg, profile=plan.profile)]
        robots = {r: f.result() for r, f in futures.items()}
    return RaceTable(name, vehicle.name, laps, plan.grip, own, robots, plan.estimate_s, tests,
                     chosen_springs(tests, own) if grip is None else springs, plan.margin_m,
                     wings_deg, plan.profile, ident, model, plan)


@dataclass
class FieldTable:
    """A field race (issue 19): how racingline's line was made (`table`, its calibration, with
    no robot raced alone; `team`, the other racingline cars'), and the race's finishing
    order."""

    table: RaceTable
    result: FieldResult
    slot: int  # racingline's grid slot (0: pole)
    team: tuple[RaceTable, ...] = ()  # racingline's drivers 2, 3, ...

    def ours(self) -> RaceResult | None:
        return next((r for _n, i, _s, r in self.result.rows
                     if r.module == "racingline" and i == 1), None)

    def rows(self) -> list[dict]:
        winner = self.result.rows[0][3] if self.result.rows else None
        ours = self.ours()
        led = laps_led(ours.telemetry if ours else None)
        out = []
        for pos, (name, idx, slot, r) in enumerate(self.result.rows, start=1):
            behind = None
            if winner is not None and r.time_s is not None and winner.time_s is not None \
                    and r.laps == winner.laps:
                behind = r.time_s - winner.time_s
            row = {"position": pos, "driver": name, "module": r.module, "index": idx,
                   "grid": slot + 1, "laps": r.laps, "total_time_s": r.time_s,
                   "gap_s": behind, "best_lap_s": r.best_lap_s, "damage": r.damage,
                   "laps_led": sum(1 for s in led if s == slot)}
            if r.module == "racingline":
                row.update(racecraft(r.telemetry, led, slot))
                row["damage_by"] = damage_sources(r.telemetry)
            out.append(row)
        return out

    def text(self) -> str:
        head = self.table.text().splitlines()[0].replace(
            f"{self.table.laps} laps from a standing start; ", "")
        cars = "racingline" if not self.team else f"{len(self.team) + 1} racingline cars"
        lines = [head]
        for i, t in enumerate(self.team, start=2):
            wings = "the car's" if t.wings_deg is None else "/".join(f"{w:g}" for w in t.wings_deg)
            grip = "-" if t.grip is None else f"x{t.grip:.3f}"
            est = "-" if t.estimate_s is None else f"{t.estimate_s:.3f} s"
            lines.append(f"racingline {i}: its line at grip {grip} (estimate {est}), "
                         f"wings {wings}")
        lines += [f"one race of {self.result.laps} laps with {len(self.result.rows)} cars, "
                  f"{cars} from grid slot {self.slot + 1}",
                 f"{'pos':>3s} {'driver':14s} {'grid':>4s} {'laps':>4s} {'total_s':>9s} "
                 f"{'gap_s':>8s} {'best_lap_s':>10s} {'damage':>6s} {'led':>3s}"]
        rows = self.rows()
        for row in rows:
            total = "-" if row["total_time_s"] is None else f"{row['total_time_s']:.3f}"
            gap = "-" if row["gap_s"] is None else f"{row['gap_s']:+.3f}"
            best = "-" if row["best_lap_s"] is None else f"{row['best_lap_s']:.3f}"
            lines.append(f"{row['position']:3d} {row['driver']:14s} {row['grid']:4d} "
                         f"{row['laps']:4d} {total:>9s} {gap:>8s} {best:>10s} "
                         f"{row['damage']:6.0f} {row['laps_led']:3d}")
        for ours in (r for r in rows if r["module"] == "racingline"):
            first = "-" if ours["first_led_lap"] is None else str(ours["first_led_lap"])
            lines.append(f"{ours['driver']}: {ours['overtakes']} overtakes ({ours['passes']} "
                         f"passes begun), overtaken {ours['overtaken']} times, "
                         f"{ours['contacts']} contacts, in the "
                         f"lead from lap {first}")
        return "\n".join(lines)

    def to_json(self) -> dict:
        out = self.table.to_json()
        del out["rows"], out["best_lap_s"]
        out.update({"field": list(self.result.grid), "grid_slot": self.slot + 1,
                    "finish": self.rows()})
        if self.team:
            out["team"] = [{"driver": f"racingline {i}", "wings_deg": t.wings_deg,
                            "grip": t.grip, "estimate_s": t.estimate_s}
                           for i, t in enumerate(self.team, start=2)]
        return out


def laps_led(tele: dict[str, np.ndarray] | None) -> list[int]:
    """The grid slot (0: pole) of the car that led each completed lap at the line, from
    racingline's log (the leader's slot and laps at each row: TORCS sorts its cars by
    position)."""
    if tele is None or "leader_laps" not in tele:
        return []
    laps, slots = tele["leader_laps"].astype(int), tele["leader_slot"].astype(int)
    out = []
    for k in range(1, len(laps)):
        if laps[k] > laps[k - 1] and laps[k] >= 2:  # lap laps[k] - 1 done (lap 1: the start)
            out.append(int(slots[k]))
    return out


SOURCES = ("ahead", "beside", "behind", "alone")  # where racingline's damage came from
BESIDE_M = 2.0  # m: a car whose centre is this close along the line is beside the robot
REACH_M = 7.0  # m: a car farther along the line than this is out of reach (about a car's length
# and a metre more, the robot's own test for a contact, `near_car`)


def damage_sources(tele: dict[str, np.ndarray] | None) -> dict[str, float]:
    """racingline's damage split by where the nearest car was as it rose (its log's
    `near_gap_m`, centre to centre along the line at each row): `ahead` (more than BESIDE_M in
    front: the robot ran into it), `beside`, `behind` (it ran into the robot), `alone` (no car
    within REACH_M: a wall, a kerb, a landing), and `lap1`, the part of the damage taken on the
    first lap, from the grid. Rows 0.1 s apart: a knock is counted at the row after it, with
    that row's nearest car."""
    out = dict.fromkeys((*SOURCES, "lap1"), 0.0)
    if tele is None or "near_gap_m" not in tele or len(tele["damage"]) < 2:
        return out
    rise = np.diff(tele["damage"].astype(np.float64))
    gap = tele["near_gap_m"][1:]
    hit = rise > 0.0
    where = np.select([np.abs(gap) >= REACH_M, gap > BESIDE_M, gap < -BESIDE_M],
                      ["alone", "ahead", "behind"], "beside")
    for name in SOURCES:
        out[name] = float(rise[hit & (where == name)].sum())
    out["lap1"] = float(rise[hit & (tele["lap"][1:] <= 1)].sum())
    return out


def racecraft(tele: dict[str, np.ndarray] | None, led: list[int], slot: int) -> dict:
    """racingline's overtakes and times overtaken (its race position's steps), the passes it
    began (`passes`: the rows where the log's car being passed, `pass_car`, turns to another
    car; a pass held over its rows counts once), its contacts (episodes of damage rising with
    another car within reach: the robot's count) and the first lap it led at the line (None:
    never)."""
    if tele is None or "race_pos" not in tele:
        return {"overtakes": 0, "overtaken": 0, "passes": 0, "contacts": 0,
                "first_led_lap": None}
    steps = np.diff(tele["race_pos"].astype(int))
    first = next((k + 1 for k, s in enumerate(led) if s == slot), None)
    passes = 0
    if "pass_car" in tele:
        car = tele["pass_car"].astype(int)
        passes = int(np.sum((car[1:] >= 0) & (car[1:] != car[:-1])) + (car[0] >= 0))
    return {"overtakes": int(-steps[steps < 0].sum()), "overtaken": int(steps[steps > 0].sum()),
            "passes": passes, "contacts": int(tele["contacts"][-1]), "first_led_lap": first}


def field_race(torcs: Torcs, name: str, track: Track, vehicle: Vehicle,
               field: tuple[tuple[str, int], ...], laps: int = 10, grid: str = "last",
               seed: int = 0, teammates: tuple = (), **kwargs) -> FieldTable:
    """racingline's robot (its line calibrated by test races alone, as `race` makes it, with
    `kwargs`) in one race of `laps` laps against the robots of `field` ((robot, count):
    `field.parse_field`), every car a `vehicle.name`, racingline starting where `grid` says
    ("last", "first", or "random" with `seed`: `field.grid_slot`). `teammates`: more
    racingline cars, each the car with its own wings (`race`'s `wings`: None, "best" or
    (front, rear) deg) and its own line for them, on the slots behind racingline's (in front
    of it from the last slot)."""
    entries = field_entries(torcs.datadir, field, vehicle.name)  # bad names fail now
    if len(teammates) + 1 > MAX_RACINGLINE:
        raise InputError(f"--teammates: at most {MAX_RACINGLINE - 1} more racingline cars")
    at = grid_slot(len(entries), grid, seed)  # where racingline's cars start in the grid
    table = race(torcs, name, track, vehicle, laps=min(laps, 3), vs=(), **kwargs)
    team = tuple(race(torcs, name, track, vehicle, laps=min(laps, 3), vs=(),
                      **dict(kwargs, wings=w)) for w in teammates)
    block = [("racingline", i) for i in range(1, len(team) + 2)]
    if grid == "last":  # racingline's car last, its teammates in front of it
        block = block[1:] + block[:1]
    slot = at + (len(team) if grid == "last" else 0)
    robots = [(e.module, e.idx) for e in entries]
    drivers = robots[:at] + block + robots[at:]
    # each line with its pass lines (`plan.with_pass_lines`), on the track the plans were made
    # on, for the car with the wings its setup has
    resampled = track.resample(SPACING_M)
    plans = [(with_pass_lines(t.plan, resampled, vehicle if t.wings_deg is None else
                              torcs_car(torcs.datadir, vehicle.name, t.wings_deg).vehicle),
              t.springs) for t in (table, *team)]
    result = drive_field(torcs, name, vehicle.name, plans, laps, drivers,
                         robotdef_copies(torcs.datadir, entries, vehicle.name))
    return FieldTable(table, result, slot, team)
