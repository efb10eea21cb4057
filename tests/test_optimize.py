"""Optimizers (5.4): bounds (5.3), honesty of the reported figures, what each objective
improves, the genetic algorithm's elitism and seeding, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.objectives import OBJECTIVES, objective
from racingline.optimize import LineProblem, genetic, linear, optimize
from racingline.track import Track

GA = {"population": 20, "generations": 15}


@pytest.fixture(scope="module")
def club():
    return builtin_track("club")


@pytest.fixture(scope="module")
def gt():
    return Vehicle.preset("gt")


def centre_value(track, car, name, mode="flying"):
    return objective(track.points(track.centerline_offsets(car.width_m)), car, name, mode=mode)


def assert_within_bounds(result, track, car):
    lo, hi = track.bounds(car.width_m)
    assert result.offsets.shape == (track.n,)
    assert np.all(result.offsets >= lo) and np.all(result.offsets <= hi)
    # the whole car on the track: the line's distance from each edge is at least half the car
    edge_left = track.xy + track.width_left_m[:, None] * track.normals
    edge_right = track.xy - track.width_right_m[:, None] * track.normals
    half = car.width_m / 2 - 1e-9
    assert np.all(np.hypot(*(result.points - edge_left).T) >= half)
    assert np.all(np.hypot(*(result.points - edge_right).T) >= half)


def assert_honest(result, track, car, mode="flying"):
    """Every reported figure is that of the returned line."""
    np.testing.assert_array_equal(result.points, track.points(result.offsets))
    lap = lap_time(result.points, car, mode=mode, mu_scale=track.mu_scale)
    assert result.time_s == lap.time_s
    assert result.lap.length_m == lap.length_m
    np.testing.assert_array_equal(result.lap.v_mps, lap.v_mps)
    assert result.objective_value == pytest.approx(
        objective(result.points, car, result.objective, mode=mode), rel=1e-12)


# ---------------------------------------------------------------- bounds, every objective


@pytest.mark.parametrize("name", OBJECTIVES)
def test_linear_stays_on_track_and_improves_its_objective(club, gt, name):
    res = optimize(club, gt, method="linear", objective=name)
    assert res.method == "linear" and res.objective == name
    assert_within_bounds(res, club, gt)
    assert_honest(res, club, gt)
    assert res.objective_value < centre_value(club, gt, name) * 0.99
    assert res.evaluations > 0 and res.iterations > 0 and res.history == ()
    assert res.runtime_s >= 0


@pytest.mark.parametrize("name", OBJECTIVES)
def test_ga_stays_on_track(club, gt, name):
    res = optimize(club, gt, method="ga", objective=name, seed=3, **GA)
    assert_within_bounds(res, club, gt)
    assert_honest(res, club, gt)
    assert len(res.history) == GA["generations"] + 1
    assert res.history[-1] == pytest.approx(res.objective_value, rel=1e-12)
    assert res.iterations == GA["generations"]
    assert res.evaluations >= GA["population"] * (GA["generations"] + 1) // 2


def test_objectives_match_their_definitions(club, gt):
    """length = sum d_i, curvature = sum kappa_i^2 (5.8), angles = sum phi_i^2 (5.9)."""
    rng = np.random.default_rng(0)
    lo, hi = club.bounds(gt.width_m)
    p = club.points(rng.uniform(lo, hi) * 0.3)
    lap = lap_time(p, gt)
    a = p - np.roll(p, 1, axis=0)
    b = np.roll(p, -1, axis=0) - p
    phi = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1))
    assert objective(p, gt, "time") == pytest.approx(lap.time_s, rel=1e-12)
    assert objective(p, gt, "length") == pytest.approx(np.hypot(*b.T).sum(), rel=1e-12)
    assert objective(p, gt, "curvature") == pytest.approx(np.sum(lap.curvature_1pm**2),
                                                          rel=1e-12)
    assert objective(p, gt, "angles") == pytest.approx(np.sum(phi**2), rel=1e-12)
    with pytest.raises(InputError, match="unknown objective"):
        objective(p, gt, "speed")


# ---------------------------------------------------------------- what each objective does


@pytest.fixture(scope="module")
def budapest_time_line():
    track = tum_track("Budapest")
    car = Vehicle.preset("gt")
    return track, car, optimize(track, car, method="linear", objective="time")


def test_linear_time_line_beats_centre_line_on_a_real_track(budapest_time_line):
    track, car, res = budapest_time_line
    centre = lap_time(track.xy, car).time_s
    assert res.time_s < 0.96 * centre  # at least 4 % faster (about 7 % here)
    assert_within_bounds(res, track, car)
    assert_honest(res, track, car)
    assert res.objective_value == res.time_s
    # a real racing line: it uses the track's width (kerb to kerb somewhere)
    lo, hi = track.bounds(car.width_m)
    assert np.isclose(res.offsets, lo, atol=0.05).any() and np.isclose(res.offsets, hi,
                                                                        atol=0.05).any()


def test_length_line_is_shorter_and_curvature_line_is_less_curved(club, gt):
    centre = club.points(club.centerline_offsets(gt.width_m))
    short = optimize(club, gt, method="linear", objective="length")
    smooth = optimize(club, gt, method="linear", objective="curvature")
    centre_lap = lap_time(centre, gt)
    assert short.lap.length_m < centre_lap.length_m - 20.0
    k2 = np.sum(smooth.lap.curvature_1pm**2)
    assert k2 < 0.95 * np.sum(centre_lap.curvature_1pm**2)
    # each objective wins at its own game
    assert short.lap.length_m < smooth.lap.length_m
    assert k2 < np.sum(short.lap.curvature_1pm**2)


def test_linear_time_objective_from_a_given_start_never_worse(club, gt):
    start = optimize(club, gt, method="linear", objective="length").offsets
    res = optimize(club, gt, method="linear", objective="time", init=start)
    assert res.time_s <= lap_time(club.points(start), gt).time_s
    # from the centre line itself (no warm start) single-vertex moves on time barely move
    # (thesis 5.4.1, "resolution"), but the result is never worse than the start
    centre = optimize(club, gt, method="linear", objective="time", init="centerline")
    assert centre.time_s <= lap_time(club.xy, gt).time_s


def test_linear_accepts_line_points_as_init(club, gt):
    """An (m, 2) start line is projected onto the normals: the centre line densified is
    the centre line, and a length run from it equals a run from offsets 0."""
    xy = np.vstack([club.xy, club.xy[:1]])
    dense = np.empty((2 * club.n, 2))
    dense[0::2], dense[1::2] = club.xy, (xy[:-1] + xy[1:]) / 2
    a = optimize(club, gt, method="linear", objective="length", init=dense)
    b = optimize(club, gt, method="linear", objective="length", init=np.zeros(club.n))
    np.testing.assert_allclose(a.offsets, b.offsets, atol=1e-6)


def test_linear_standing_start(club, gt):
    res = optimize(club, gt, method="linear", objective="time", mode="standing")
    assert res.lap.mode == "standing" and res.lap.v_mps[0] == 0.0
    assert_honest(res, club, gt, mode="standing")
    assert res.time_s < 0.99 * lap_time(club.xy, gt, mode="standing").time_s


# ---------------------------------------------------------------- the genetic algorithm


@pytest.mark.parametrize("name", ["time", "curvature"])
def test_ga_best_never_worsens_and_improves_random_start(club, gt, name):
    res = optimize(club, gt, method="ga", objective=name, seed=5, **GA)
    h = np.array(res.history)
    assert np.all(np.diff(h) <= 0)  # elitism
    assert h[-1] < h[0]  # from random lines it does learn something in 15 generations


@pytest.mark.parametrize("name", ["time", "length", "angles"])
def test_ga_never_ends_worse_than_its_seeded_line(club, gt, name):
    seed_line = optimize(club, gt, method="linear", objective="curvature").offsets
    init_value = objective(club.points(seed_line), gt, name)
    res = optimize(club, gt, method="ga", objective=name, init=seed_line, seed=1, **GA)
    assert res.history[0] <= init_value * (1 + 1e-12)
    assert np.all(np.diff(res.history) <= 0)
    assert res.objective_value <= init_value * (1 + 1e-12)
    cl = optimize(club, gt, method="ga", objective=name, init="centerline", seed=1, **GA)
    assert cl.objective_value <= centre_value(club, gt, name) * (1 + 1e-12)


def test_ga_same_seed_same_result_other_seed_other_result(club, gt):
    a = optimize(club, gt, method="ga", seed=11, **GA)
    b = optimize(club, gt, method="ga", seed=11, **GA)
    c = optimize(club, gt, method="ga", seed=12, **GA)
    np.testing.assert_array_equal(a.offsets, b.offsets)
    assert a.history == b.history and a.time_s == b.time_s
    assert not np.array_equal(a.offsets, c.offsets)
    assert a.history != c.history


def test_linear_is_deterministic(gt):
    oval = builtin_track("oval")
    a = optimize(oval, gt, method="linear")
    b = optimize(oval, gt, method="linear")
    np.testing.assert_array_equal(a.offsets, b.offsets)
    assert a.time_s == b.time_s and a.evaluations == b.evaluations


def test_genetic_operators(club, gt):
    problem = LineProblem(club, gt, "time")
    lo, hi = problem.bounds
    rng = np.random.default_rng(0)
    pop = lo + rng.random((10, club.n)) * (hi - lo)
    # fitness of a population = the objective of each line
    obj, _closed, mu, kdf, kd, pm, mode = problem.kernel_args
    fit = genetic.evaluate_population(club.xy, np.ascontiguousarray(club.normals), pop, obj,
                                      mu, kdf, kd, pm, mode)
    for row, f in zip(pop, fit, strict=True):
        assert f == pytest.approx(lap_time(club.points(row), gt).time_s, rel=1e-12)
    # children: round(0.35 N) crossover pairs plus mutated copies, all inside the bounds
    children = genetic.breed(pop, lo, hi, rng)
    assert len(children) >= 2 * round(genetic.CROSSOVER_RATE * len(pop))
    assert np.all(children >= lo) and np.all(children <= hi)
    # selection: the best 90 % in order, then clones of the best; the best always survives
    pool_fit = np.array([5.0, 1.0, 4.0, 3.0, 2.0, 9.0, 8.0, 7.0, 6.0, 0.5, 10.0, 11.0])
    pool = np.arange(len(pool_fit), dtype=float)[:, None] * np.ones((1, 3))
    chosen, chosen_fit = genetic.select(pool, pool_fit, 10)
    assert len(chosen) == 10
    np.testing.assert_array_equal(chosen_fit[:9], np.sort(pool_fit)[:9])
    assert chosen_fit[9] == pool_fit.min()
    np.testing.assert_array_equal(chosen[:, 0], [9, 1, 4, 3, 2, 0, 8, 7, 6, 9])


def test_resolution_scheme_interpolates_removed_vertices():
    """(5.10): a removed vertex gets the mean of its neighbours' offsets (wrapping on a loop)."""
    coarse = np.array([1.0, 3.0, -1.0])
    o = linear.expand(coarse, np.array([0, 2, 4]), 6, closed=True)
    np.testing.assert_array_equal(o, [1.0, 2.0, 3.0, 1.0, -1.0, 0.0])
    o = linear.expand(coarse, np.array([0, 2, 4]), 5, closed=False)
    np.testing.assert_array_equal(o, [1.0, 2.0, 3.0, 1.0, -1.0])
    assert linear.step_schedule(1.0, 0.2) == [1.0, 0.5, 0.25]


def test_resolution_scheme_open_track_last_vertex():
    """An open track of 6 vertices keeps 0, 2, 4; vertex 5 has one neighbour (4), so it should
    get its offset, -1. expand() averages o[4] with o[5] itself, which is garbage."""
    junk = np.full(6, 1e300)  # leave recognisable garbage where np.empty will look
    del junk
    o = linear.expand(np.array([1.0, 3.0, -1.0]), np.array([0, 2, 4]), 6, closed=False)
    assert o[5] == -1.0


def test_bad_arguments_raise_input_error(club, gt):
    with pytest.raises(InputError, match="unknown method"):
        optimize(club, gt, method="annealing")
    with pytest.raises(InputError, match="no option 'generations'"):
        optimize(club, gt, method="linear", generations=3)
    with pytest.raises(InputError, match="needs 545 offsets"):
        optimize(club, gt, method="linear", init=np.zeros(10))
    with pytest.raises(InputError, match="unknown init"):
        optimize(club, gt, method="linear", init="middle")
    with pytest.raises(InputError, match="unknown objective"):
        optimize(club, gt, method="ga", objective="speed", **GA)
    with pytest.raises(InputError, match="narrower than the car"):
        optimize(club, gt.replace(width_m=11.5), method="linear")


@pytest.mark.parametrize("car", ["formula", "road"])
@pytest.mark.parametrize("mode", ["flying", "standing", "open"])
def test_incremental_time_evaluation_gives_the_same_line_as_full_passes(club, car, mode):
    """The windowed lap-time update must make exactly the decisions of full re-evaluation."""
    vehicle = Vehicle.preset(car)
    track = club
    if mode == "open":  # a point-to-point stage: the first 300 vertices of the club circuit
        track = Track("stage", club.xy[:300], club.width_right_m[:300],
                      club.width_left_m[:300], closed=False)
    fast = optimize(track, vehicle, method="linear", mode=mode, min_step_m=0.004)
    full = optimize(track, vehicle, method="linear", mode=mode, min_step_m=0.004,
                    incremental=False)
    np.testing.assert_array_equal(fast.offsets, full.offsets)
    assert fast.time_s == full.time_s
    assert fast.iterations == full.iterations


@pytest.mark.parametrize("method", ["mincurv", "shortest", "spring"])
def test_curvature_family_through_optimize_is_honest_and_on_track(club, gt, method):
    res = optimize(club, gt, method=method)
    assert res.method == method
    assert_within_bounds(res, club, gt)
    assert_honest(res, club, gt)
    with pytest.raises(InputError, match="no option"):
        optimize(club, gt, method=method, population=3)


PIN_METHODS = ["linear", "ga", "mintime", "mincurv", "shortest", "spring"]


@pytest.mark.parametrize("method", PIN_METHODS)
def test_pins_hold_for_every_method(club, gt, method):
    """The patent's pins: the line passes through each pinned point (to 1 cm)."""
    pins = [(120.0, -2.0), (1002.5, 3.0), (2000.0, 0.0)]
    options = GA if method == "ga" else {}
    res = optimize(club, gt, method=method, pins=pins, **options)
    s = np.concatenate([club.s_m, [club.length_m]])
    loop = np.vstack([club.xy, club.xy[:1]])
    for st, off in pins:
        centre = np.array([np.interp(st, s, loop[:, 0]), np.interp(st, s, loop[:, 1])])
        i = int(np.argmin(np.hypot(*(res.track.xy - centre).T)))
        assert np.hypot(*(res.track.xy[i] - centre)) < 1e-9  # a vertex sits on the station
        expected = centre + off * res.track.normals[i]
        assert np.hypot(*(res.points[i] - expected)) < 0.01
    assert_within_bounds(res, res.track, gt)
    assert res.time_s == lap_time(res.points, gt).time_s


def test_pins_change_the_line_only_where_they_must(club, gt):
    free = optimize(club, gt, method="mincurv")
    pinned = optimize(club, gt, method="mincurv", pins=[(1002.5, -4.0)])
    assert pinned.time_s > free.time_s  # a constraint can only cost time here
    with pytest.raises(InputError, match="off the track"):
        optimize(club, gt, method="linear", pins=[(100.0, 50.0)])
    with pytest.raises(InputError, match="outside the track"):
        optimize(club, gt, method="linear", pins=[(1e6, 0.0)])


@pytest.mark.parametrize("method", ["linear", "mintime"])
def test_optimizers_honour_the_grip_map(club, gt, method):
    """On a track with a wet sector, the line optimised for it is faster there (in the wet)
    than the line optimised for the dry track."""
    scale = np.ones(club.n)
    scale[(club.s_m > 1200) & (club.s_m < 1500)] = 0.6
    wet_track = Track(club.name, club.xy, club.width_right_m, club.width_left_m, scale)
    dry = optimize(club, gt, method=method)
    wet = optimize(wet_track, gt, method=method)
    assert wet.time_s == lap_time(wet.points, gt, mu_scale=scale).time_s
    assert wet.time_s < lap_time(dry.points, gt, mu_scale=scale).time_s
    assert not np.array_equal(wet.offsets, dry.offsets)
