"""Optimizers (5.4): bounds (5.3), honesty of the reported figures, what each objective
improves, the genetic algorithm's elitism and seeding, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import tum_track

from racingline import InputError, Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.objectives import OBJECTIVES, objective
from racingline.optimize import (
    LIMIT,
    METHODS,
    SUCCESS,
    LineProblem,
    MethodResult,
    Progress,
    genetic,
    linear,
    optimize,
    registry,
)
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


def random_line(track, car, seed=2):
    lo, hi = track.bounds(car.width_m)
    return np.random.default_rng(seed).uniform(lo, hi)


@pytest.mark.parametrize("name", ["time", "curvature"])
def test_ga_best_never_worsens_and_improves_random_start(club, gt, name):
    res = optimize(club, gt, method="ga", objective=name, init=random_line(club, gt), seed=5,
                   **GA)
    h = np.array(res.history)
    assert np.all(np.diff(h) <= 0)  # elitism
    assert h[-1] < h[0]  # from random lines it does learn something in 15 generations


@pytest.mark.parametrize("name", ["time", "curvature"])
@pytest.mark.parametrize("seed", [0, 5])
def test_ga_without_init_is_never_slower_than_the_centre_line(club, gt, name, seed):
    """`--method ga` without `--init` returned a 765.7 s lap on Spa (centre line 158.0 s): its
    first generation was random lines alone. The centre line is one of them now, and elitism
    keeps the best, so the GA never ends worse than the centre line."""
    res = optimize(club, gt, method="ga", objective=name, seed=seed, **GA)
    centre = centre_value(club, gt, name)
    assert res.history[0] <= centre * (1 + 1e-12)
    assert res.objective_value <= centre * (1 + 1e-12)
    if name == "time":
        assert res.time_s <= lap_time(club.points(club.centerline_offsets(gt.width_m)),
                                      gt).time_s
    # with a start line the first generation is exactly what it was (the same draws)
    given = optimize(club, gt, method="ga", objective=name, seed=seed,
                     init=club.centerline_offsets(gt.width_m), **GA)
    np.testing.assert_array_equal(given.offsets, res.offsets)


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
    start = random_line(club, gt)
    a = optimize(club, gt, method="ga", init=start, seed=11, **GA)
    b = optimize(club, gt, method="ga", init=start, seed=11, **GA)
    c = optimize(club, gt, method="ga", init=start, seed=12, **GA)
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
    ka = problem.kernel_args
    fit = genetic.evaluate_population(club.xy, np.ascontiguousarray(club.normals), pop, ka.obj,
                                      ka.mu, ka.kdf, ka.kd, ka.pm, ka.mode, ka.env, ka.road)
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


# ---------------------------------------------------------------- registry, results, progress


def test_each_method_is_registered_once_with_the_options_of_its_signature():
    """The options are read from the run functions' signatures, not a hand-kept table: each
    is a keyword of the run (or of what it hands its keywords to), and each such keyword is an
    option (less callback and seed, which optimize passes itself)."""
    import inspect

    assert METHODS == ("linear", "ga", "mintime", "mincurv", "shortest", "spring", "nlp")
    expect = {
        "linear": {"step_m", "min_step_m", "fine_step_m", "levels", "min_points", "warm_start",
                   "max_sweeps", "sweep_tol", "incremental"},
        "ga": {"population", "generations"},
        "mintime": {"levels", "min_points", "memory", "precondition", "schedule",
                    "coarse_schedule"},
        "mincurv": {"iterations", "relinearise", "tol_m"},
        "shortest": {"iterations", "tol_m"},
        "spring": {"iterations", "stiffness", "damping"},
    }
    for name, options in expect.items():
        assert set(registry.get(name).options) == options, name
    nlp_run = inspect.signature(registry.nlp.run).parameters
    assert set(registry.get("nlp").options) == {
        k for k, v in nlp_run.items() if v.kind is v.KEYWORD_ONLY and k != "callback"}
    assert registry.get("ga").seeded and not registry.get("linear").seeded

    def run(problem, init=None, *, alpha=1.0, callback=None, seed=0, **rest):
        raise AssertionError("not called")

    assert registry.keyword_options(run) == ("alpha",)
    with pytest.raises(ValueError, match="registered already"):
        registry.register("ga", run, "step")


def test_unknown_options_name_the_method_and_its_options(club, gt):
    with pytest.raises(InputError, match=r"method 'spring' has no option 'population' "
                                         r"\(options: damping, iterations, stiffness\)"):
        optimize(club, gt, method="spring", population=3)
    # progress bars are the caller's business now: no progress= in optimize
    with pytest.raises(InputError, match="no option 'progress'"):
        optimize(club, gt, method="mincurv", progress=True)
    with pytest.raises(InputError, match="unknown method 'annealing' \\(methods: linear, ga,"):
        optimize(club, gt, method="annealing")


CHEAP = [("linear", {"objective": "curvature"}), ("ga", GA), ("mintime", {}), ("mincurv", {}),
         ("shortest", {}), ("spring", {})]


@pytest.mark.parametrize(("method", "kw"), CHEAP)
def test_every_method_returns_one_result_type_and_says_how_it_ended(club, gt, method, kw):
    res = optimize(club, gt, method=method, **kw)
    assert res.status == SUCCESS and res.success and res.message
    summary = res.summary()
    assert summary["status"] == SUCCESS and summary["message"] == res.message
    problem = LineProblem(club, gt, kw.get("objective", "time"))
    start = None if method != "linear" else club.centerline_offsets(gt.width_m)
    kwargs = {k: v for k, v in kw.items() if k != "objective"}
    out = registry.get(method).run(problem, start, **kwargs)
    assert isinstance(out, MethodResult)
    np.testing.assert_array_equal(out.offsets, res.offsets)
    assert (out.evaluations, out.iterations) == (res.evaluations, res.iterations)


def test_linear_says_why_it_stopped(club, gt):
    full = optimize(club, gt, method="linear", objective="curvature")
    assert full.status == SUCCESS and "down to a step of 0.00195 m" in full.message
    capped = optimize(club, gt, method="linear", objective="curvature", max_sweeps=3)
    assert capped.status == LIMIT and "max_sweeps=3" in capped.message
    assert capped.iterations == 3
    warm = optimize(builtin_track("oval"), gt, method="linear")  # time: the warm starts
    assert warm.message.startswith("from the ") and "warm starts: curvature, angles" in warm.message


@pytest.mark.parametrize(("method", "kw"), CHEAP)
def test_progress_events_move_and_leave_the_line_as_it_is(club, gt, method, kw):
    """Every method reports through optimize's callback: a start, its own steps (numbered, in
    the registry's unit, fractions that never go back), a last event; with or without a
    callback the line is bit for bit the same."""
    events: list[Progress] = []
    res = optimize(club, gt, method=method, callback=events.append, **kw)
    assert events[0].stage == "start" and events[0].step == 0 and events[0].fraction == 0.0
    last = events[-1]
    assert last.done and last.fraction == 1.0 and last.stage == res.message
    inner = events[1:-1]
    assert len(inner) >= 2 and not any(e.done for e in inner)
    assert [e.step for e in inner] == list(range(1, len(inner) + 1))
    assert {e.method for e in events} == {method}
    assert {e.unit for e in events} == {registry.get(method).unit}
    fractions = [e.fraction for e in events if e.fraction is not None]
    assert fractions == sorted(fractions) and all(0.0 <= f <= 1.0 for f in fractions)
    if method == "ga":
        assert len(inner) == GA["generations"] and inner[-1].fraction == 1.0
        assert [e.value for e in inner] == list(res.history[1:])
    if method == "mintime":
        assert inner[-1].fraction == 1.0  # its last stage is the last of its schedule
    plain = optimize(club, gt, method=method, **kw)
    np.testing.assert_array_equal(res.offsets, plain.offsets)
    assert res.time_s == plain.time_s and res.iterations == plain.iterations


def test_a_failed_run_still_ends_its_progress(club, gt):
    events: list[Progress] = []
    with pytest.raises(InputError, match="minimises lap time"):
        optimize(club, gt, method="mintime", objective="length", callback=events.append)
    assert events[-1].done and events[-1].stage == "stopped"


def test_console_bar_shows_the_events_and_closes_itself():
    import io

    from racingline.console import OptimizeBar, optimize_progress

    assert optimize_progress(False) is None
    out = io.StringIO()
    bar = OptimizeBar(file=out)
    bar(Progress("mincurv", "start", None, 0.0, 0, "step"))
    bar(Progress("mincurv", "QP 1/2: OSQP at eps 0.0001", None, 0.0, 1, "step"))
    assert bar.bar is not None and bar.bar.n == 1
    bar(Progress("mincurv", "QP 1/2: sum kappa^2 0.02", 0.02, 0.5, 2, "step"))
    assert bar.bar.n == 2
    bar.bar.refresh()
    assert "QP 1/2: sum kappa^2 0.02" in out.getvalue() and "50 % done" in out.getvalue()
    bar(Progress("mincurv", "1 QP", 57.6, 1.0, 2, "step", done=True))
    assert bar.bar is None  # closed at the run's last event


def test_nlp_falls_back_to_its_start_line_and_says_so(club, gt, monkeypatch):
    """When IPOPT's line is slower under the passes than its start, nlp returns the start
    line; that used to be silent."""
    lo, hi = club.bounds(gt.width_m)
    worse = MethodResult(np.where(np.arange(club.n) % 2 == 0, lo, hi), 0.0, 7, 7, LIMIT,
                         "Maximum_Iterations_Exceeded")

    def fake(problem, init, *, callback=None, **options):
        return worse.replace(value=problem.evaluate(worse.offsets))

    monkeypatch.setattr(registry.nlp, "run_isolated", fake)
    res = optimize(club, gt, method="nlp", init="centerline")
    np.testing.assert_array_equal(res.offsets, club.centerline_offsets(gt.width_m))
    assert res.status == LIMIT
    assert res.message.startswith("Maximum_Iterations_Exceeded; fell back to the start line")
    assert res.summary()["message"] == res.message
