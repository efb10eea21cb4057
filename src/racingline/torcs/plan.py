"""racingline's plan for a TORCS car and a test race of it, shared by the calibration
(`calibration`) and the race (`race`).

A plan is mintime's line on the exported track (resampled every SPACING_M) for the car at a
grip factor (`at_grip`), with a margin to spare on each side (MARGIN_M unless given), under a
lap-time model (`laptime.MODELS`: the thesis's point mass, or the car's own envelope from the
vehicle's `[dynamics]`: the line is that model's fastest and the speeds its own) on the
track's 3-D road (`racingline.road`: its centre's heights and its banking), and the
estimate's speeds: on that road ("flat": the centre's heights, `road.road_of`), or over
TORCS's heights under the line itself with the banking, the slope and the vertical
curvature in the grip, with or without the caps on crests and in dips (PROFILES,
`elevation.road_profile`). racingline's robot drives it (`drive_plan`); a test race is judged
clean (`judge`) when every lap is completed with no damage and every corner of the car inside
the edges.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..csvfile import write_table
from ..errors import InputError
from ..laptime import MODELS, lap_time
from ..optimize import optimize
from ..passing import GAP_M, pass_line
from ..road import road_of
from ..track import Track
from ..vehicle import Vehicle
from .car import SPRING_FACTOR, race_setup
from .elevation import line_heights, road_profile
from .install import Torcs
from .run import FieldResult, RaceResult, run_field, run_race

SPACING_M = 3.0  # the exported track is resampled this finely for the plans
MARGIN_M = 1.5  # a plan's margin on each side of the car, unless given
PASS_SIDE_M = GAP_M  # m: the room a pass line leaves beside the car passed (the robot's 0.8)
PROFILES = ("flat", "road", "caps")  # the plan's speeds: on the centre's road (no line
# heights), over the road under the line, and that capped on crests and in dips
# (`elevation.road_profile`)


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
    model: str = "point-mass"  # the lap-time model of the line and its speeds (MODELS)
    # the pass lines at the line's points (`with_pass_lines`): the left one's offset from the
    # line and its speed, the right one's (None: none)
    pass_lines: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class Test:
    """A test race of a plan: its result, whether it was clean and why not, and the plan's
    and setup's choices it tested."""

    grip: float
    result: RaceResult
    clean: bool
    why: str
    springs: float = SPRING_FACTOR  # the car setup's spring factor (`car.race_setup`)
    margin_m: float = MARGIN_M  # the line's margin on each side of the car
    wings_deg: tuple[float, float] | None = None  # the setup's wing angles (None: the car's)
    profile: str = "flat"  # the plan's speed profile, of PROFILES
    plan: Plan | None = field(default=None, repr=False, compare=False)  # the plan raced

    @property
    def estimate_s(self) -> float | None:
        """The plan's estimate of the lap (None without the plan)."""
        return None if self.plan is None else self.plan.estimate_s


def check_model(model: str) -> str:
    """`model` if it is one of the lap-time models (`laptime.MODELS`), else a one-line error
    naming --model."""
    if model not in MODELS:
        raise InputError(f"--model: expected {' or '.join(MODELS)}, got '{model}'")
    return model


def at_grip(vehicle: Vehicle, grip: float) -> Vehicle:
    """The car at grip factor `grip`: the point mass's mu and downforce scaled together
    (`Vehicle.at_grip`), and the car model's own tyre friction (`Dynamics.tyre_mu`, where
    the vehicle has one) by the same factor; the car model's physical downforce
    (`aero_downforce_coefficient`) stays: the factor is on the tyres, which is what the
    car model leaves to the calibration. The point mass's figures are `Vehicle.at_grip`'s."""
    car = vehicle.at_grip(grip)
    d = vehicle.dynamics
    if d is None or d.tyre_mu <= 0.0 or grip == 1.0 or not math.isfinite(grip):
        return car
    return car.replace(dynamics=dataclasses.replace(d, tyre_mu=d.tyre_mu * grip))


def plan_line(track: Track, vehicle: Vehicle, grip: float, margin_m: float | None = None,
              local: np.ndarray | None = None, z_m: np.ndarray | None = None,
              wings_deg: tuple[float, float] | None = None, profile: str = "caps",
              cap_mps: np.ndarray | None = None, model: str = "point-mass",
              narrow_m: np.ndarray | None = None) -> Plan:
    """mintime's line for the car at grip factor `grip` (`at_grip`), scaled by `local` at
    each vertex (the grip map learnt from test laps; None: 1 everywhere), with `narrow_m`
    more margin on each side at each vertex (learnt where the car left the edges; kept to
    what leaves the car a metre of the track), under the lap-time
    `model` (its fastest line, its speeds); with the track's heights `z_m` at its vertices,
    the speeds follow `profile` (of PROFILES, `road_plan`); `cap_mps` caps them further at
    the track's vertices (learnt). `wings_deg` names the setup's wings `vehicle` was made
    with (`car.torcs_car`)."""
    car = at_grip(vehicle, grip)
    margin_m = MARGIN_M if margin_m is None else margin_m
    if local is not None:
        track = local_grip(track, local)
    # the line on the core's 3-D road (the centre's heights and the banking, `racingline.road`),
    # its speeds over TORCS's heights under the line itself (`road_plan`)
    shape = track
    if narrow_m is not None and np.any(narrow_m > 0.0):
        spare = 0.5 * (track.width_m - car.width_m - 2.0 * margin_m) - 0.5
        room = np.minimum(spare, np.minimum(track.width_right_m, track.width_left_m))
        cut = np.clip(np.asarray(narrow_m, dtype=np.float64), 0.0, np.maximum(room, 0.0))
        shape = shape.with_widths(track.width_right_m - cut, track.width_left_m - cut)
    res = optimize(shape, car.widened(margin_m), model=check_model(model))
    est = lap_time(res.points, car, mu_scale=track.mu_scale, model=model,
                   road=road_of(track))
    plan = Plan(grip, res.points, np.asarray(est.v_mps[:len(res.points)]), est.time_s,
                margin_m, wings_deg, model=model)
    if z_m is None or profile == "flat":
        if cap_mps is None:
            return plan
        z_m, profile = np.zeros(track.n), "flat"  # capped: over the banking alone
    return road_plan(plan, track, vehicle, z_m, profile, cap_mps)


def local_grip(track: Track, local: np.ndarray) -> Track:
    """`track` with its grip multiplier (1 where it has none) scaled by the grip map `local`
    at each vertex."""
    base = track.mu_scale if track.mu_scale is not None else np.ones(track.n)
    return track.with_mu_scale(base * local)


def road_plan(plan: Plan, track: Track, vehicle: Vehicle, z_m: np.ndarray,
              profile: str = "caps", cap_mps: np.ndarray | None = None) -> Plan:
    """`plan`'s line (on `track` for `vehicle`) with the speed profile over the heights `z_m`
    at the track's vertices (either form of `elevation.line_heights`; the line's point i is
    the offset of vertex i, so its heights are the road's there): the road's
    vertical curvature in the grip and, for the profile "caps", the crests' and dips' caps
    (`elevation.road_profile`); `cap_mps` caps the speeds further."""
    z_line = line_heights(track, plan.points, z_m)
    v, time_s = road_profile(plan.points, z_line, at_grip(vehicle, plan.grip), track.mu_scale,
                             profile == "caps", cap_mps=cap_mps, model=plan.model,
                             banking_rad=track.banking_rad)
    return dataclasses.replace(plan, v_mps=v, estimate_s=time_s, profile=profile,
                               cap_mps=cap_mps)


def resample_heights(track: Track, z_m: np.ndarray, resampled: Track) -> np.ndarray:
    """The heights `z_m` at `track`'s vertices (one per vertex, or each edge's: a column each)
    carried to `resampled`'s (`Track.resample` keeps the loop's start and spaces its vertices
    evenly along it)."""
    s = resampled.s_m / resampled.length_m * track.length_m
    z = np.asarray(z_m, dtype=np.float64)
    cols = [np.interp(s, track.s_m, c, period=track.length_m) for c in z.reshape(len(z), -1).T]
    return cols[0] if z.ndim == 1 else np.column_stack(cols)


def with_pass_lines(plan: Plan, track: Track, vehicle: Vehicle) -> Plan:
    """`plan` (a line through `track`'s vertices, for `vehicle`) with a pass line to each side
    (`passing.pass_line`): the fastest line for the car at the plan's grip and margin beside a
    car that drives the plan's own line, PASS_SIDE_M between them, squeezed onto the edge where
    the track leaves no room; its speeds are the plan's times the pass line's over the plan
    line's estimate (the plan's profile and learnt caps carried over)."""
    if len(plan.points) != track.n:
        raise ValueError(f"the plan has {len(plan.points)} points, the track {track.n} vertices")
    car = at_grip(vehicle, plan.grip)
    other = np.einsum("ij,ij->i", plan.points - track.xy, track.normals)
    free = lap_time(plan.points, car, mu_scale=track.mu_scale, model=plan.model,
                    road=road_of(track)).v_mps[:track.n]
    wide = car.widened(plan.margin_m)
    # the corridor's reach, half of each car's width and the gap (`pass_corridor`), is the
    # car's width and PASS_SIDE_M: the widened car carries the margin on its side already
    cols = []
    for side in ("left", "right"):
        pl = pass_line(track, wide, other, side, gap_m=0.0, squeeze=True, model=plan.model,
                       other_width_m=car.width_m + 2.0 * (PASS_SIDE_M - plan.margin_m),
                       init=other)  # mintime clips its start into the corridor
        cols += [pl.offsets_m - other, plan.v_mps * pl.v_mps / free]
    return dataclasses.replace(plan, pass_lines=np.column_stack(cols))


def write_plan(path: Path, plan: Plan) -> None:
    """The plan as the robot reads it: x_m, y_m, v_mps per point, and with its pass lines
    (`with_pass_lines`) their offsets from the line and speeds, left then right."""
    cols = {"x_m": plan.points[:, 0], "y_m": plan.points[:, 1], "v_mps": plan.v_mps}
    if plan.pass_lines is not None:
        for k, name in enumerate(("left_m", "v_left_mps", "right_m", "v_right_mps")):
            cols[name] = plan.pass_lines[:, k]
    write_table(path, cols, fmt="%.4f")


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
    with _robot_files(torcs, car, plan, laps, springs) as (path, env):
        return run_race(torcs, name, "racingline", car, laps=laps, line_csv=path, env=env)


def drive_field(torcs: Torcs, name: str, car: str, plans: list[tuple[Plan, float]],
                laps: int, drivers: list[tuple[str, int]], robotdefs: dict[str, str]
                ) -> FieldResult:
    """`drive_plan` in one race with a field: `drivers` (module, index) in grid order,
    racingline's ("racingline", i) among them driving `plans[i - 1]` (a plan and its car
    setup's spring factor: `field`, `run.run_field`)."""
    with ExitStack() as stack:
        racers = [stack.enter_context(_robot_files(torcs, car, plan, laps, springs))
                  for plan, springs in plans]
        return run_field(torcs, name, car, drivers, robotdefs, laps, racers)


@contextmanager
def _robot_files(torcs: Torcs, car: str, plan: Plan, laps: int, springs: float):
    """The line file and the robot's environment (its setup, its time limit) for a race of
    `plan`, in a temporary folder while the race runs."""
    with tempfile.TemporaryDirectory(prefix="racingline-line-") as tmp:
        path = Path(tmp) / "line.csv"
        write_plan(path, plan)
        setup = Path(tmp) / "setup.xml"
        setup.write_text(race_setup(torcs.datadir, car, springs, plan.wings_deg))
        # a car stuck off the track gives up after three times the plan's laps and a minute
        limit = 3.0 * laps * plan.estimate_s + 60.0
        yield path, {"RACINGLINE_MAX_TIME_S": f"{limit:.0f}", "RACINGLINE_SETUP": str(setup)}


def run_test(torcs: Torcs, name: str, car: str, plan: Plan, laps: int,
             springs: float = SPRING_FACTOR, note: str = "") -> Test:
    """A test race of `plan` (`drive_plan`), judged (`judge`; `note` added to why); one where
    TORCS itself crashes (a segfault, once on alpine-2 in car1-trb1 in the car model's scan)
    is not clean, with no lap, instead of ending the calibration."""
    try:
        res = drive_plan(torcs, name, car, plan, laps, springs)
    except InputError as err:
        if "TORCS exited with" not in str(err):
            raise
        res = RaceResult("racingline", car, name, 0, None, None, 0.0, None)
        return Test(plan.grip, res, False, f"TORCS crashed ({err})" + note, springs,
                    plan.margin_m, plan.wings_deg, plan.profile, plan)
    ok, why = judge(res, laps)
    return Test(plan.grip, res, ok, why + note, springs, plan.margin_m, plan.wings_deg,
                plan.profile, plan)
