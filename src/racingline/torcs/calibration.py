"""The calibration of racingline's plan for a TORCS car by test races (`plan`): of `laps` laps
from a standing start each, judged clean when every lap is completed with no damage and every
corner of the car inside the edges. Its figures are one `CalibrationSettings`
(DEFAULT_SETTINGS unless given).

1. a global grip factor (mu and downforce together) scanned over `grip_scan` (lower while no
   test is clean), each with two margins, in two car setups (`setups`: the car's springs and
   stiffer ones, which keep a suspension from bottoming out at speed or on a bump, for some
   ground effect) and with each of the PROFILES (`calibrate`): the car's clean and unclean
   grips interleave near its limit (a crash is chaotic), so a bisection would stop at the
   first unclean one;
2. a grip map learnt from above the best clean factor (`learn_grip`, `learn_chains`): where a
   test came near an edge or off its line, the grip of the stretch before the spot is lowered;
   where it was knocked on its line (a dip, a bump, a landing), its speed there is capped; the
   line is planned again; a clean round raises the global factor; where the car leaves the
   edges again at a lowered spot, the line's margin grows there, and where the plan's speed
   before a spot was the crests' and dips' caps', not the grip's, the speed is capped there
   instead (the car model's settings).
   Where the best clean factor is low (a bumpy track), also from `learn_high` over the road's
   heights.

The car's wings are chosen by the lap-time model (`choose_wings`) and raced against the car's
own (`test_wings`); its power and drag can be fitted to a test race (`identify`). The fastest
clean test is racingline's race (the races are deterministic); with the car model's settings,
the fastest of those the car follows, its best lap within 2 % of its plan's estimate
(`preference`), where one does. `calibrate_car` makes the vehicle
file of `racingline torcs car --calibrate`.

The settings name the lap-time model of every plan (`CalibrationSettings.model`).
DEFAULT_SETTINGS are the point mass's, whose prediction is 6-16 % under the raced lap, so it
scans widely (72 test races on g-track-1). CAR_SETTINGS start from the car's own model (the
TORCS car's `[dynamics]`): its cornering speeds at a grip factor near 0.9 are TORCS's within
about 1 %, so a few grips around it, one margin, one setup and one learning chain suffice
(at most 12 test races with the wing test).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..laptime import lap_time
from ..road import road_of
from ..track import Track
from ..vehicle import RHO, Vehicle
from .car import SPRING_FACTOR, Identified, identify_power_drag, torcs_car, wing_ranges
from .elevation import centre_heights, line_heights, road_profile, road_slope
from .install import Torcs
from .plan import (
    MARGIN_M,
    PROFILES,
    SPACING_M,
    Plan,
    Test,
    at_grip,
    drive_plan,
    judge,
    local_grip,
    plan_line,
    road_plan,
    run_test,
)
from .run import RaceResult
from .tracks import export_track, track_heights


@dataclass(frozen=True)
class CalibrationSettings:
    """The calibration's figures (the defaults are the benchmark's, bench/bench_torcs.py):
    change one with `dataclasses.replace(DEFAULT_SETTINGS, grip_scan=(...))`."""

    model: str = "point-mass"  # the lap-time model of every plan (`laptime.MODELS`)
    # the scan (`calibrate`)
    grip_scan: tuple[float, ...] = (0.76, 0.82, 0.88, 0.94, 1.00, 1.06)
    grip_lower: float = 0.9  # while no test of the scan is clean (or, with follow_tolerance,
    # none clean is followed): the next grip below,
    lower_times: int = 4  # this many times at most
    setups: tuple[float, ...] = (1.0, SPRING_FACTOR)  # the car's springs, and stiffer
    margins_m: tuple[float, ...] = (1.0, MARGIN_M)  # the line's margins on each side
    # trouble in a test lap (`trouble_spots`)
    edge_spare_m: float = 0.3  # a corner of the car nearer an edge than this
    lateral_limit_m: float = 1.2  # the car further than this from its line
    knock_lateral_m: float = 0.6  # a knock with the car nearer its line came from the road
    # where no test of the scan is clean but one was damaged only by knocks on its line (all
    # laps: a dip, a bump, a landing, which a lower grip does not take away),
    # no lower grips: the chain learns the knocks' caps from the highest such grip instead,
    # with the lower grips' test races as more rounds (`knocked_only`)
    knock_start: bool = False
    # the grip map (`learn_grip`)
    learn_rounds: int = 12
    learn_step: float = 0.93  # the grip before a trouble spot is scaled by this
    learn_raise: float = 1.04  # and the global grip by this after a round without trouble
    learn_before_m: float = 120.0  # the stretch before a spot whose grip is lowered
    learn_after_m: float = 30.0  # and after it
    knock_step: float = 0.93  # the speed at a knock on the line is capped to this share
    knock_around_m: float = 9.0  # over this much before and after the spot
    # where the plan's speed in a trouble spot's stretch is held down by the crests' and
    # dips' caps (a bumpy stretch: a lower grip would not slow it), it is capped there to
    # this share of the plan's instead; 1: never
    bump_step: float = 1.0
    # where a round's car left the edges at a spot whose grip an earlier round had lowered
    # (the slower car still went off: a bumpy corner), the line's margin there grows by this
    # on each side, over learn_margin_around_m before and after the spot, to at most
    # learn_margin_max_m more; 0: never
    learn_margin_m: float = 0.0
    learn_margin_around_m: float = 30.0
    learn_margin_max_m: float = 2.0
    # the learning chains (`learn_chains`)
    learn_above: tuple[float, ...] = (1.04, 1.12)  # two chains start this much above the
    # best clean grip of the scan
    learn_high: tuple[float, ...] = (0.88, 0.94)  # and, where that grip is below these, two
    learn_high_rounds: int = 18  # more from them over the road's heights without the global
    # caps (the knock caps learnt instead), with more rounds: a bumpy track (ole-road-1) is
    # clean at a low global grip only, where the grip map would make the car clean at a high one
    # the power and drag (`identify`, `fit_power_drag`)
    identify_grip: float = 0.85  # the grip factor of the test race they are identified from
    identify_range: tuple[float, float] = (0.5, 1.2)  # kept only within these shares of the
    # derived power
    # the wings (`choose_wings`, `test_wings`)
    wing_grip: float = 0.9  # the wings are chosen by the point mass at this grip factor,
    wing_scales: tuple[float, ...] = tuple(np.round(np.arange(0.4, 2.51, 0.15), 2))  # of
    # the car's wings' downforce scaled by these,
    wing_gain: float = 0.003  # and kept only if they gain this share of the lap on the own
    wing_test_grips: tuple[float, ...] = (0.88, 0.94)  # and then raced against the car's own
    # at these grips
    profiles: tuple[str, ...] = PROFILES  # the scan's speed profiles (with the heights; the
    # flat one without them), each only where it changes the plan
    # the race kept (`preference`): of the clean tests, the fastest whose best lap is within
    # this share of its plan's estimate (a plan the car follows: its prediction is what the
    # car does), else the fastest; None: the fastest clean test, followed or not
    follow_tolerance: float | None = None
    # the test races a calibration takes at most, the wing tests included: the learning chains
    # get the rounds the scan left (in turn, `budgeted`; a chain left none is not run); None:
    # the chains' own rounds
    test_budget: int | None = None


DEFAULT_SETTINGS = CalibrationSettings()
#: the car model's calibration: its prediction is already close, so the grip is scanned from
#: the factor at which its cornering speeds are TORCS's (0.90 on g-track-1 in car1-trb1:
#: the apexes within 1 %) to 1.02, in racingline's setup with the plan's margin over the
#: road's heights with its caps, the wings tested at one grip, one learning chain of a few
#: rounds: at most 2 + 3 + 2 lower grips (where none of the scan is clean) + 5 = 12 races,
#: and the chain gets the rounds the scan left of those 12 (`test_budget`: where the wings
#: were not tested or no lower grip was raced, up to 9 rounds);
#: where the scan was only knocked on its line, its lower grips' two races are rounds of a
#: chain from the highest knocked grip instead (g-track-3's landing, ole-road-1's dips), and
#: a knock is the road's wherever the car was within lateral_limit_m of its line (on
#: g-track-3 it landed 0.63 m off it); a spot after a bumpy stretch caps the speed there
#: (`bump_step`: on ole-road-1's climbing S the grip map went down to 0.6 and car1-ow1 still
#: left the road, its plan's speed there being the bumps' caps)
CAR_SETTINGS = CalibrationSettings(
    model="car", grip_scan=(0.90, 0.96, 1.02), lower_times=2, setups=(SPRING_FACTOR,),
    margins_m=(MARGIN_M,), learn_rounds=5, learn_above=(1.03,), learn_high=(),
    wing_grip=0.9, wing_test_grips=(0.9,), profiles=("caps",), knock_lateral_m=1.2,
    knock_start=True, follow_tolerance=0.02, test_budget=12, learn_margin_m=0.5,
    bump_step=0.93)
Progress = Callable[[Test], None]  # told each test race as it is judged
BOUND_SHARE = 0.99  # a plan's speed below this share of its profile's without caps is the
# caps' (`learn_grip`'s bump_step)


def preference(plan: Plan, result: RaceResult,
               settings: CalibrationSettings = DEFAULT_SETTINGS) -> tuple[bool, float]:
    """The sort key of a clean test race of `plan` (lower is better): whether the car did not
    follow the plan (its best lap further than the settings' `follow_tolerance` from the
    plan's estimate; never with None), then the best lap. A plan above what the car can do
    races faster than one it follows (the robot at its limit; bench/bench_torcs_gap.py): the
    car model's calibration keeps the plan whose prediction the car makes good."""
    best = result.best_lap_s if result.best_lap_s is not None else 1e9
    tol = settings.follow_tolerance
    off = tol is not None and not abs(best / plan.estimate_s - 1.0) <= tol
    return off, best


def unclean_preference(result: RaceResult) -> tuple[bool, int, float, float]:
    """The sort key of a test race where none is clean (lower is better): one with a timed
    lap, then the most laps completed, then the least damage, then the best lap (a race
    that ends off the edges but undamaged comes first). On ole-road-1 (car1-trb1) the
    calibration had raced no lap (the last test of its scan) where a chain's round had done
    all three with 137 points of damage."""
    best = result.best_lap_s if result.best_lap_s is not None else 1e9
    return result.best_lap_s is None, -result.laps, result.damage, best


def calibrate(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
              z_m: np.ndarray | None = None, wings_deg: tuple[float, float] | None = None,
              settings: CalibrationSettings = DEFAULT_SETTINGS, callback: Progress | None = None
              ) -> tuple[Plan, RaceResult, list[Test]]:
    """The grip factor, line margin, car setup (spring factor, `car.race_setup`) and speed
    profile whose line laps fastest and clean, of the settings' `grip_scan` x `margins_m` x
    `setups` x (with the track's heights `z_m`) the PROFILES where each changes the plan (and
    below the lowest grip, by `grip_lower`, while none is clean or, with the settings'
    `follow_tolerance`, none clean is followed, `lower_times` at most); every
    test is a race of `laps` laps from a standing start, two side by side.
    `chosen_springs(tests, result)` tells the setup of the returned result, the plan its
    profile."""
    tests: list[Test] = []  # each with its plan (`run_test`), in the order raced

    def run(batch: list[float]) -> None:
        plans = []  # planned first, then raced
        for grip in batch:
            for margin in settings.margins_m:
                flat = plan_line(track, vehicle, grip, margin, wings_deg=wings_deg,
                                 model=settings.model)
                if z_m is None or "flat" in settings.profiles:
                    plans.append(flat)
                if z_m is None:
                    continue
                # over the road's heights, and capped on crests and dips, where each tells
                road = road_plan(flat, track, vehicle, z_m, "road")
                capped = road_plan(flat, track, vehicle, z_m, "caps")
                alone = len(settings.profiles) == 1  # the one profile, whatever it changes
                if "road" in settings.profiles and (
                        alone or abs(road.estimate_s - flat.estimate_s) > 1e-6 * flat.estimate_s):
                    plans.append(road)
                if "caps" in settings.profiles and (
                        alone or capped.estimate_s > road.estimate_s * (1.0 + 1e-6)):
                    plans.append(capped)
        jobs = [(plan, springs) for plan in plans for springs in settings.setups]
        with ThreadPoolExecutor(max_workers=2) as pool:
            raced = list(pool.map(lambda job: run_test(torcs, name, vehicle.name, job[0], laps,
                                                       job[1]), jobs))
        for test in raced:
            tests.append(test)
            if callback is not None:
                callback(test)

    def kept() -> Test | None:
        clean = [t for t in tests if t.clean]
        return min(clean, key=lambda t: preference(t.plan, t.result, settings), default=None)

    run(list(settings.grip_scan))
    low = min(settings.grip_scan)
    for _ in range(settings.lower_times):
        best = kept()
        if best is not None and not preference(best.plan, best.result, settings)[0]:
            break  # a clean test the car follows (any clean one without follow_tolerance)
        if best is None and settings.knock_start and any(knocked_only(t, laps, settings)
                                                         for t in tests):
            break
        low *= settings.grip_lower
        run([low])
    best = kept() or tests[-1]
    return best.plan, best.result, tests


def knocked_only(test: Test, laps: int,
                 settings: CalibrationSettings = DEFAULT_SETTINGS) -> bool:
    """Whether `test`'s damage came only from knocks on its line: every lap done and each
    step of its damage where the car was inside the edges within the settings'
    `knock_lateral_m` of its line (`trouble_spots`' knocks): the road's doing, which the
    chain's speed caps take away where a lower global grip would not (the grip map takes
    the car's excursions elsewhere)."""
    res, tele = test.result, test.result.telemetry
    if test.clean or res.laps < laps or res.damage <= 0 or tele is None:
        return False
    hit = np.flatnonzero(np.diff(tele["damage"]) > 0) + 1
    return len(hit) > 0 and bool(np.all(
        (np.abs(tele["lateral_error_m"][hit]) < settings.knock_lateral_m)
        & (tele["edge_m"][hit] > 0.0)))


def chosen_springs(tests: list[Test], result: RaceResult) -> float:
    """The spring factor of the test that gave `result`."""
    return next((t.springs for t in tests if t.result is result), SPRING_FACTOR)


_NONE = np.zeros(0, dtype=int)


def _episode_starts(mask: np.ndarray) -> np.ndarray:
    """The samples where `mask` turns true (the first of each episode)."""
    return np.flatnonzero(mask & ~np.concatenate([[False], mask[:-1]]))


def _stations(tele: dict[str, np.ndarray], track: Track, *samples: np.ndarray
              ) -> tuple[np.ndarray, ...]:
    """For each array of telemetry samples, the nearest of `track`'s vertices to each."""
    from scipy.spatial import cKDTree

    tree = cKDTree(track.xy)
    return tuple(_NONE if len(k) == 0 else
                 tree.query(np.column_stack([tele["x_m"][k], tele["y_m"][k]]))[1]
                 for k in samples)


def _around(s_m: np.ndarray, k: int, length_m: float, before_m: float, after_m: float
            ) -> np.ndarray:
    """Which of the loop's stations (at distances `s_m` around `length_m`) lie from
    `before_m` before station k to `after_m` after it."""
    ahead = (s_m - s_m[k]) % length_m
    return (ahead <= after_m) | (ahead >= length_m - before_m)


def trouble_spots(result: RaceResult, track: Track,
                  settings: CalibrationSettings = DEFAULT_SETTINGS
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the telemetry, the track stations where the car came within the settings'
    `edge_spare_m` of an edge, more than `lateral_limit_m` off its line or was knocked away
    from it (the first such sample of each episode); and those where it was knocked on its
    line (within `knock_lateral_m`, inside the edges: the road's doing, a dip, a bump or a
    landing), with its speed there (m/s)."""
    tele = result.telemetry
    if tele is None:
        return _NONE, _NONE, np.zeros(0)
    late = tele["t_s"] > 3.0  # not the grid and the first metres from it
    hit = np.concatenate([[False], np.diff(tele["damage"]) > 0]) & late
    on_line = (np.abs(tele["lateral_error_m"]) < settings.knock_lateral_m) & \
        (tele["edge_m"] > 0.0)
    knocks = np.flatnonzero(hit & on_line)
    bad = (tele["edge_m"] < settings.edge_spare_m) | \
        (np.abs(tele["lateral_error_m"]) > settings.lateral_limit_m) | hit
    bad &= late & ~(hit & on_line)
    starts, knocked = _stations(tele, track, _episode_starts(bad), knocks)
    return np.unique(starts), knocked, tele["v_mps"][knocks]


def off_edges(result: RaceResult, track: Track) -> np.ndarray:
    """The track stations where the car left the edges (a corner of it beyond one; the first
    sample of each episode) after the grid, from the telemetry."""
    tele = result.telemetry
    if tele is None:
        return _NONE
    off = (tele["edge_m"] < 0.0) & (tele["t_s"] > 3.0)
    return np.unique(_stations(tele, track, _episode_starts(off))[0])


def learn_grip(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, grip: float,
               laps: int = 3, rounds: int | None = None, springs: float = SPRING_FACTOR,
               margin_m: float = MARGIN_M, z_m: np.ndarray | None = None,
               wings_deg: tuple[float, float] | None = None, profile: str = "caps",
               settings: CalibrationSettings = DEFAULT_SETTINGS,
               callback: Progress | None = None, seed: RaceResult | None = None
               ) -> tuple[Plan, RaceResult, list[Test]]:
    """A grip map and speed caps learnt by test laps from the global `grip` (`trouble_spots`)
    over `rounds` rounds (None: the settings' `learn_rounds`): where the car came near an edge
    or off its line, the grip is lowered by `learn_step` over the `learn_before_m` before the
    spot (the braking and turn-in that led there) to `learn_after_m` after it; where it was
    knocked on its line, the speed is capped to `knock_step` of the knock's over
    `knock_around_m` either side (a lower grip would not slow it on a straight); a run with no
    such spot raises the global grip by `learn_raise`; where the car left the edges at a
    spot whose grip an earlier round lowered, the line's margin grows there
    (`learn_margin_m`); each round plans the line again. The
    preferred clean run wins (`preference`: the fastest, of those the car follows if the
    settings say so). `seed`: a test race already run of this plan (the scan's), learnt
    from before the first round instead of racing it again."""
    rounds = settings.learn_rounds if rounds is None else rounds
    local = np.ones(track.n)
    cap = np.full(track.n, np.inf)
    narrow = np.zeros(track.n)  # more margin on each side (m), learnt
    s = track.s_m
    length = track.length_m
    tests: list[Test] = []
    best: tuple[Plan, RaceResult] | None = None

    def learn(res: RaceResult, grip: float, plan: Plan) -> float:
        """The grip map and caps updated from `res`, a race of `plan` (in place); the global
        grip after it."""
        spots, knocks, v_knock = trouble_spots(res, track, settings)
        if len(spots) == 0 and len(knocks) == 0:  # clean with room: ask for more everywhere
            return grip * settings.learn_raise
        bound = np.zeros(track.n, dtype=bool)  # where speed caps hold the plan down
        if settings.bump_step < 1.0 and z_m is not None and plan.profile == "caps":
            free = road_plan(plan, local_grip(track, local), vehicle, z_m,
                             "road").v_mps  # the same grip map, no caps
            bound = plan.v_mps < BOUND_SHARE * free
        if settings.learn_margin_m > 0.0:
            for k in off_edges(res, track):
                if local[k] < 1.0:  # lowered before, and still off: more margin around it
                    around = settings.learn_margin_around_m
                    near = _around(s, k, length, around, around)
                    narrow[near] = np.minimum(narrow[near] + settings.learn_margin_m,
                                              settings.learn_margin_max_m)
        window = np.zeros(track.n, dtype=bool)
        for k in spots:
            window |= _around(s, k, length, settings.learn_before_m, settings.learn_after_m)
        local[window] *= settings.learn_step
        bumpy = window & bound
        cap[bumpy] = np.minimum(cap[bumpy], settings.bump_step * plan.v_mps[bumpy])
        for k, v in zip(knocks, v_knock, strict=True):
            near = _around(s, k, length, settings.knock_around_m, settings.knock_around_m)
            # below the car's speed there or the plan's, the lower: a car that lands from a
            # crest has sped up in the air above its plan (dirt-2's hump at 180 m in
            # car1-trb1: landing at 13.7 m/s on a plan of 11.6, the cap never came down)
            cap[near] = np.minimum(cap[near], settings.knock_step * min(v, plan.v_mps[k]))
        return grip

    def planned(grip: float) -> Plan:
        return plan_line(track, vehicle, grip, margin_m, local=local, z_m=z_m,
                         wings_deg=wings_deg, profile=profile,
                         cap_mps=cap.copy() if np.isfinite(cap).any() else None,
                         model=settings.model,
                         narrow_m=narrow if narrow.any() else None)

    if seed is not None:
        grip = learn(seed, grip, planned(grip))
    for _ in range(rounds):
        plan = planned(grip)
        wider = f", {narrow.max():.1f} m more margin" if narrow.any() else ""
        test = run_test(torcs, name, vehicle.name, plan, laps, springs,
                        f" (grip map, min {local.min():.2f}, {np.isfinite(cap).sum()} capped"
                        f"{wider})")
        res, ok = test.result, test.clean
        tests.append(test)
        if callback is not None:
            callback(tests[-1])
        if ok and (best is None or preference(plan, res, settings)
                   < preference(best[0], best[1], settings)):
            best = (plan, res)
        grip = learn(res, grip, plan)
    if best is None:
        return plan, res, tests
    return best[0], best[1], tests


def learn_chains(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, plan: Plan,
                 result: RaceResult, tests: list[Test], laps: int = 3,
                 z_m: np.ndarray | None = None, wings_deg: tuple[float, float] | None = None,
                 settings: CalibrationSettings = DEFAULT_SETTINGS, callback: Progress | None = None,
                 spent: int = 0) -> tuple[Plan, RaceResult, list[Test]]:
    """After the scan (`calibrate`: its `plan`, `result` and `tests`; `spent` test races
    before it, the wing tests, `test_wings`), grip maps learnt
    (`learn_grip`) from the settings' `learn_above` times its best clean grip in the chosen
    setup, margin and profile, and where that grip is below `learn_high`, also from those
    grips over the road's heights ("road", with `z_m`) for `learn_high_rounds`: two chains side
    by side. A clean chain replaces the scan's choice where it is preferred (`preference`:
    faster, of those the car follows if the settings say so) or that was not clean; where no
    test is clean, the race is the one that went furthest with the least damage
    (`unclean_preference`). With the settings' `test_budget`, the chains' rounds are what
    the wing tests and the scan left of it (`budgeted`). The plan, result and all the tests,
    the scan's first, are returned."""
    tests = list(tests)
    springs, margin = chosen_springs(tests, result), plan.margin_m
    clean = [t.grip for t in tests if t.clean and t.springs == springs
             and t.margin_m == margin and t.profile == plan.profile]
    top = max(clean) if clean else plan.grip
    jobs = [(top * f, plan.profile, settings.learn_rounds) for f in settings.learn_above]
    seed = None
    knocked = [t for t in tests if settings.knock_start and not clean
               and knocked_only(t, laps, settings)]
    if knocked:  # from the highest grip only the road knocked, with the lower grips' races
        start = max(knocked, key=lambda t: t.grip)
        lowered = sum(1 for t in tests if t.grip < min(settings.grip_scan))
        springs, margin, seed = start.springs, start.margin_m, start.result
        jobs = [(start.grip, start.profile,
                 settings.learn_rounds + settings.lower_times - lowered)]
    if settings.learn_high and top < min(settings.learn_high):
        high = "road" if z_m is not None else plan.profile
        jobs += [(g, high, settings.learn_high_rounds) for g in settings.learn_high]
    if settings.test_budget is not None:
        rounds = budgeted([job[2] for job in jobs], settings.test_budget - spent - len(tests))
        jobs = [(g, prof, r) for (g, prof, _), r in zip(jobs, rounds, strict=True) if r > 0]
    with ThreadPoolExecutor(max_workers=2) as learners:
        chains = list(learners.map(
            lambda job: learn_grip(torcs, name, track, vehicle, job[0], laps, rounds=job[2],
                                   springs=springs, margin_m=margin, z_m=z_m,
                                   wings_deg=wings_deg, profile=job[1], settings=settings,
                                   callback=callback, seed=seed),
            jobs))
    for plan2, result2, tests2 in chains:
        tests += tests2
        clean1, clean2 = judge(result, laps)[0], judge(result2, laps)[0]
        if clean2 and (not clean1 or preference(plan2, result2, settings)
                       < preference(plan, result, settings)):
            plan, result = plan2, result2
    if not judge(result, laps)[0]:  # none clean: the race that went furthest, least damaged
        raced = [t for t in tests if t.plan is not None]
        if raced:
            best = min(raced, key=lambda t: unclean_preference(t.result))
            if unclean_preference(best.result) < unclean_preference(result):
                plan, result = best.plan, best.result
    return plan, result, tests


def budgeted(rounds: list[int], left: int) -> list[int]:
    """The chains' `rounds` fitted to the `left` test races of a budget: the chains in turn
    get one more round each while some are left, or one fewer (the last first) while they
    take more than that; none below zero. The chains' first rounds are the same either way
    (the races are deterministic), so a larger budget only adds test races."""
    out = list(rounds)
    if not out:
        return out
    k = 0
    while sum(out) < left:
        out[k % len(out)] += 1
        k += 1
    k = len(out) - 1
    while sum(out) > max(left, 0):
        if out[k] > 0:
            out[k] -= 1
        k = k - 1 if k > 0 else len(out) - 1
    return out


def identify(torcs: Torcs, name: str, track: Track, vehicle: Vehicle, laps: int = 3,
             z_m: np.ndarray | None = None, wings_deg: tuple[float, float] | None = None,
             settings: CalibrationSettings = DEFAULT_SETTINGS
             ) -> tuple[Vehicle, Identified | None]:
    """`vehicle` with the power and drag identified (`car.identify_power_drag`) from the
    full-throttle telemetry of a test race on its line at the settings' `identify_grip`, the
    road's slope from the heights `z_m` at the track's vertices taken out; as given (and
    None) where too few samples qualify or the power is not within `identify_range` of the
    car's. TORCS's car accelerates less than its peak power says (it shifts through the
    revs): car1-trb1 fits at 300-343 kW over g-track-1, forza, e-track-4 and aalborg against
    the derived 372."""
    plan = plan_line(track, vehicle, settings.identify_grip, wings_deg=wings_deg,
                     model=settings.model)
    res = drive_plan(torcs, name, vehicle.name, plan, laps)
    ident = fit_power_drag(res, track, vehicle, z_m, settings)
    return (vehicle, None) if ident is None else (ident.vehicle(vehicle), ident)


def fit_power_drag(result: RaceResult, track: Track, vehicle: Vehicle,
                   z_m: np.ndarray | None = None,
                   settings: CalibrationSettings = DEFAULT_SETTINGS) -> Identified | None:
    """`car.identify_power_drag` on a race's telemetry, with the road's slope at each sample
    from the heights `z_m` at `track`'s vertices; None where too few samples qualify or the
    power is not within the settings' `identify_range` of `vehicle`'s (a fit too far from the
    car to trust)."""
    tele = result.telemetry
    if tele is None:
        return None
    slope = None
    if z_m is not None:
        at = _stations(tele, track, np.arange(len(tele["x_m"])))[0]
        slope = road_slope(track.s_m, centre_heights(z_m), track.length_m)[at]
    ident = identify_power_drag(tele, vehicle, slope=slope)
    lo, hi = settings.identify_range
    if ident is None or not (lo <= ident.power_kw / vehicle.power_kw <= hi):
        return None
    return ident


def choose_wings(torcs: Torcs, track: Track, car: str, grip: float | None = None,
                 z_m: np.ndarray | None = None,
                 settings: CalibrationSettings = DEFAULT_SETTINGS
                 ) -> tuple[float, float] | None:
    """The wing angles (front, rear; deg) whose point mass laps `track` fastest, of TORCS car
    `car`'s wings with their downforce scaled together by each of the settings' `wing_scales`
    (the car's front/rear balance kept: the point mass does not see it) and within their
    ranges; on the line planned with the car's own wings, at `grip` (None: `wing_grip`). None
    where the car's wings are fixed or no angle gains `wing_gain` of the lap."""
    grip = settings.wing_grip if grip is None else grip
    ranges = wing_ranges(torcs.datadir, car)
    if all(lo == hi for lo, _, hi in ranges) or all(val == 0 for _, val, _ in ranges):
        return None
    base = torcs_car(torcs.datadir, car).vehicle
    model = settings.model
    line = plan_line(track, base, grip, model=model).points  # the caps change speeds only
    centre = road_of(track)

    def estimate(wings: tuple[float, float] | None) -> float:
        v = at_grip(torcs_car(torcs.datadir, car, wings).vehicle, grip)
        if z_m is None:
            return lap_time(line, v, mu_scale=track.mu_scale, model=model, road=centre).time_s
        return road_profile(line, line_heights(track, line, z_m), v, track.mu_scale,
                            model=model, banking_rad=track.banking_rad)[1]

    own = estimate(None)
    grid = []
    for f in settings.wing_scales:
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
    return grid[k] if times[k] < own * (1.0 - settings.wing_gain) else None


def test_wings(torcs: Torcs, name: str, track: Track, car: str, wings: tuple[float, float],
               laps: int = 3, settings: CalibrationSettings = DEFAULT_SETTINGS
               ) -> tuple[tuple[float, float] | None, list[Test]]:
    """`wings` (the point mass's choice, `choose_wings`) or the car's own (None): the own
    where a test race with them, on the flat plan at each of the settings'
    `wing_test_grips`, laps clean and faster than any lap with `wings`, clean or not (two
    races side by side). The point mass sees no cornering drag: on car1-ow1's e-track-4, fast
    sweepers at full throttle, the own wings (13/10) lap 1 s faster than its choice (17/13)."""
    jobs = [(w, g) for w in (wings, None) for g in settings.wing_test_grips]

    def trial(job: tuple[tuple[float, float] | None, float]) -> Test:
        w, grip = job
        plan = plan_line(track, torcs_car(torcs.datadir, car, w).vehicle, grip, wings_deg=w,
                         model=settings.model)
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


def calibrate_car(torcs: Torcs, car: str, track_name: str | None,
                  settings: CalibrationSettings = DEFAULT_SETTINGS
                  ) -> tuple[Vehicle, list[str]]:
    """TORCS car `car` as racingline's vehicle, with the notes on where its figures come from
    (`car.torcs_car`); calibrated on TORCS track `track_name` unless None: mu and downforce
    scaled by the grip factor of the fastest clean test of the scan (`calibrate`, in the car's
    own wings and power), then the power and drag fitted to that test's full-throttle laps,
    the road's slopes taken out (`fit_power_drag`), where enough samples qualify."""
    made = torcs_car(torcs.datadir, car)
    vehicle, notes = made.vehicle, list(made.notes)
    if track_name is None:
        return vehicle, notes
    track = export_track(torcs, track_name)
    plan, res, tests = calibrate(torcs, track_name, track.resample(SPACING_M), vehicle,
                                 settings=settings)
    vehicle = vehicle.at_grip(plan.grip)
    notes.append(f"calibrated on {track_name}: grip x{plan.grip:.3f} (mu and downforce), the "
                 f"fastest of a scan whose 3 test laps stayed clean (best lap "
                 f"{res.best_lap_s} s, springs x{chosen_springs(tests, res):g}; "
                 f"{len(tests)} tests)")
    ident = fit_power_drag(res, track, made.vehicle, track_heights(torcs, track_name),
                           settings)
    if ident is None:
        notes.append("power and drag: too few full-throttle samples on that track to "
                     "identify them (or a fit too far from the car's); the derived figures "
                     "stay")
        return vehicle, notes
    k0 = RHO * vehicle.frontal_area_m2 * vehicle.drag_coefficient / 2.0
    notes.append(f"power_kw, drag_coefficient identified from {ident.samples} full-throttle "
                 f"samples of those laps (m (a + g dz/ds) = P/v - k v^2, the road's slope "
                 f"taken out): P {ident.power_kw:.1f} kW (derived {vehicle.power_kw:.1f}), k "
                 f"{ident.drag_n_per_v2:.3f} N/(m/s)^2 (derived {k0:.3f}), rms "
                 f"{ident.rms_mps2:.2f} m/s^2")
    return ident.vehicle(vehicle), notes
