"""Pass lines (issue 19): the optimizer's fastest line inside a corridor beside another car."""

import numpy as np
import pytest

from racingline.circuits import resolve_track
from racingline.errors import InputError
from racingline.optimize import LineProblem, optimize
from racingline.passing import pass_corridor, pass_line
from racingline.vehicle import resolve_vehicle


@pytest.fixture(scope="module")
def club():
    track, car = resolve_track("club"), resolve_vehicle("gt")
    return track, car, optimize(track, car)


def _inside(track, car, pl):
    lo, hi = track.bounds(car.width_m)
    o = pl.offsets_m
    return bool(np.all(o >= np.maximum(lo, pl.lo_m) - 1e-9)
                and np.all(o <= np.minimum(hi, pl.hi_m) + 1e-9))


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_pass_line_stays_inside_the_track_and_the_corridor(club, side):
    track, car, free = club
    # the other car on racingline's own line over 150 m of the lap, from the first braking
    other = np.full(track.n, np.nan)
    i0 = int(np.argmax(np.diff(free.lap.v_mps[:track.n]) < 0.0))
    win = np.arange(i0, i0 + 30) % track.n
    other[win] = free.offsets[win]
    lo, hi, clear = pass_corridor(track, car, other, side, squeeze=True)
    pl = pass_line(track, car, other, side, squeeze=True)
    assert _inside(track, car, pl)
    sign = 1.0 if side == "left" else -1.0
    sep = sign * (pl.offsets_m[win] - other[win])
    # beside the other car with the gap kept (a car's width and 0.8 m) where the track has room
    assert np.all(sep[clear[win]] >= car.width_m + 0.8 - 1e-9)
    assert clear[win].any()
    # the corridor costs time: never faster than the free line, and the optimizer's line
    # beats the free line clipped into the corridor
    assert pl.result.lap.time_s >= free.lap.time_s - 1e-6
    clipped = LineProblem(track, car, corridor=(lo, hi))
    assert pl.result.lap.time_s < clipped.evaluate(clipped.clip(free.offsets))


def test_without_the_other_car_the_pass_line_is_the_free_line(club):
    track, car, free = club
    pl = pass_line(track, car, np.full(track.n, np.nan), "left")
    assert np.all(np.isinf(pl.lo_m)) and np.all(pl.clear)
    np.testing.assert_allclose(pl.offsets_m, free.offsets, atol=1e-12)


def test_a_full_lap_beside_the_line_squeezes_onto_the_edge(club):
    track, car, free = club
    pl = pass_line(track, car, free.offsets, "right", squeeze=True)
    lo, _ = track.bounds(car.width_m)
    assert _inside(track, car, pl)
    # where the free line leaves no room on the right, the pass line is on the right edge
    squeezed = ~pl.clear
    assert squeezed.any() and pl.clear.any()
    np.testing.assert_allclose(pl.offsets_m[squeezed], lo[squeezed], atol=1e-9)
    assert pl.result.lap.time_s > free.lap.time_s


def test_a_pass_with_no_room_is_a_one_line_error(club):
    track, car, _ = club
    lo, hi = track.bounds(car.width_m)
    other = np.full(track.n, np.nan)
    other[40] = hi[40]  # on the left edge: no pass on the left there
    with pytest.raises(InputError, match=r"^corridor: at vertex 40 \(s = \d+ m\)"):
        pass_line(track, car, other, "left")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"side": "middle"}, "side: expected left or right"),
    ({"other_m": np.zeros(3)}, "other_m: needs"),
    ({"gap_m": float("nan")}, "gap_m: must be >= 0"),
    ({"other_width_m": 0.0}, "other_width_m: must be > 0"),
])
def test_bad_pass_arguments_are_errors(club, kwargs, match):
    track, car, free = club
    args = {"other_m": free.offsets, "side": "left", **kwargs}
    with pytest.raises(InputError, match=match):
        pass_corridor(track, car, args.pop("other_m"), args.pop("side"), **args)


def test_the_corridor_holds_on_every_level_and_for_every_method(club):
    track, car, _ = club
    lo = np.full(track.n, -np.inf)
    hi = np.full(track.n, 0.5)  # keep the line right of 0.5 m left of the centre
    prob = LineProblem(track, car, corridor=(lo, hi))
    coarse, idx = prob.coarsen()
    np.testing.assert_array_equal(coarse.bounds[1], np.minimum(prob.bounds[1][idx], 0.5))
    assert prob.centre_offsets().max() <= 0.5
    for method in ("mintime", "mincurv", "linear"):
        res = optimize(track, car, method=method, corridor=(lo, hi))
        assert res.offsets.max() <= 0.5 + 1e-9, method
    with pytest.raises(InputError, match="corridor: an offset is NaN"):
        LineProblem(track, car, corridor=(lo, np.full(track.n, np.nan)))


def test_the_robots_line_file_carries_its_pass_lines(club, tmp_path):
    from racingline.csvfile import read_table
    from racingline.torcs.plan import PASS_SIDE_M, plan_line, with_pass_lines, write_plan
    track, car, _ = club
    plan = with_pass_lines(plan_line(track, car, 1.0), track, car)
    path = tmp_path / "line.csv"
    write_plan(path, plan)
    names = ["x_m", "y_m", "v_mps", "left_m", "v_left_mps", "right_m", "v_right_mps"]
    assert path.read_text().splitlines()[0] == ",".join(names)
    cols = read_table(path, required=names)
    base = np.einsum("ij,ij->i", plan.points - track.xy, track.normals)
    lo, hi = track.bounds(car.width_m + 2.0 * plan.margin_m)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        rel = cols[f"{side}_m"]
        # on its side of the line, on the track with the plan's margin, and beside a car on
        # the line with PASS_SIDE_M between them wherever it is not squeezed onto the edge
        assert np.all(sign * rel >= -1e-3)
        assert np.all((base + rel >= lo - 1e-3) & (base + rel <= hi + 1e-3))
        edge = hi if sign > 0 else lo
        beside = sign * rel >= car.width_m + PASS_SIDE_M - 1e-3
        on_edge = np.abs(base + rel - edge) < 1e-3
        assert np.all(beside | on_edge) and beside.mean() > 0.3
        assert np.all(cols[f"v_{side}_mps"] > 0.0)
