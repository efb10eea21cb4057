"""The lap-time model on a 3-D road (road.py, kernels.road): banking's share of the cornering
force and its load, gravity along the path, the vertical curvature's load; a flat road stays
the flat kernels' figure; mintime's exact gradient on a 3-D road."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import circle, need_module

from racingline.kernels.envelope import E_KDF, ay_max, car_corner_limit3
from racingline.laptime import lap_time, model_table
from racingline.optimize import optimize
from racingline.optimize.gradient import TimeGradient
from racingline.optimize.problem import LineProblem
from racingline.road import Road, road_of, vertical_curvature
from racingline.track import Track
from racingline.vehicle import G, Vehicle

GT = Vehicle.preset("gt")
#: a point mass with no drag, no downforce and a great deal of power: every limit is grip's
GRIPPY = GT.replace(name="grippy", mu=1.0, downforce_coefficient=0.0, drag_coefficient=0.0,
                    power_kw=1e6)


def _road(n: int, slope: float = 0.0, bank: float = 0.0, kv: float = 0.0) -> Road:
    return Road(np.full(n, slope), np.full(n, bank), np.full(n, kv))


def _kernel_curvature(xy: np.ndarray) -> float:
    return lap_time(xy, GRIPPY).curvature_1pm.mean()


@pytest.mark.parametrize("model", ["point-mass", "car"])
def test_a_level_road_times_as_the_flat_kernels(model):
    """The 3-D passes on a road with no slope, banking or crest give the flat passes' lap
    time (to rounding: the same arithmetic less a few terms that are 0)."""
    track = Track("oval", circle(150.0, 120) * [1.0, 0.6], np.full(120, 6.0), np.full(120, 6.0))
    flat = lap_time(track.xy, GT, model=model)
    level = lap_time(track.xy, GT, model=model, road=_road(track.n))
    assert level.time_s == pytest.approx(flat.time_s, rel=1e-12)
    assert np.allclose(level.v_mps, flat.v_mps, rtol=1e-10)


@pytest.mark.parametrize("bank_deg", [10.0, 25.0])
def test_a_banked_circle_corners_at_the_textbook_speed(bank_deg):
    """A left-hand circle banked with its outer edge up (negative) by phi: the steady speed
    with friction mu is v^2 = g (sin phi + mu cos phi) / (kappa (cos phi - mu sin phi))."""
    xy = circle(100.0, 200)
    k = _kernel_curvature(xy)
    phi = math.radians(bank_deg)
    v2 = G * (math.sin(phi) + math.cos(phi)) / (k * (math.cos(phi) - math.sin(phi)))
    lap = lap_time(xy, GRIPPY, road=_road(200, bank=-phi))
    assert lap.v_mps == pytest.approx(np.full(200, math.sqrt(v2)), rel=1e-12)
    assert lap.time_s == pytest.approx(lap.length_m / math.sqrt(v2), rel=1e-12)
    # banked the wrong way (outer edge down) the same circle is slower than flat
    flat = lap_time(xy, GRIPPY)
    off = lap_time(xy, GRIPPY, road=_road(200, bank=phi))
    assert off.time_s > flat.time_s > lap.time_s


def test_a_crest_unloads_and_a_dip_loads_the_car():
    """Vertical curvature kappa_v adds kappa_v v^2 to the load: on a circle of ground
    curvature kappa, v^2 = mu g / (kappa - mu kappa_v)."""
    xy = circle(100.0, 200)
    k = _kernel_curvature(xy)
    for kv in (-0.002, 0.003):
        lap = lap_time(xy, GRIPPY, road=_road(200, kv=kv))
        assert lap.v_mps == pytest.approx(np.full(200, math.sqrt(G / (k - kv))), rel=1e-12)


@pytest.mark.parametrize("slope_deg", [-6.0, 4.0])
def test_gravity_along_a_straight_ramp(slope_deg):
    """From rest up or down a straight ramp of slope theta under grip alone: the speed^2
    gains 2 (mu g cos theta - g sin theta) per metre of the path (1 / cos theta per metre on
    the ground)."""
    n = 101
    xy = np.column_stack([np.linspace(0.0, 200.0, n), np.zeros(n)])
    th = math.radians(slope_deg)
    lap = lap_time(xy, GRIPPY, mode="open", road=_road(n, slope=th))
    path = 200.0 / math.cos(th)
    assert lap.length_m == pytest.approx(path, rel=1e-12)
    a = G * math.cos(th) - G * math.sin(th)
    assert lap.v_mps[-1] == pytest.approx(math.sqrt(2.0 * a * path), rel=1e-12)
    assert lap.time_s == pytest.approx(math.sqrt(2.0 * path / a), rel=1e-12)


def test_the_road_of_a_rolling_loop():
    """Heights z = A sin(2 pi s / L) round a loop: the slope and the vertical curvature are
    the derivatives', attenuated by the Gaussian smoothing (exp(-sigma^2 w^2 / 2)); the
    banking is carried; a flat track has no road."""
    n = 400
    xy = circle(200.0, n)
    flat = Track("loop", xy, np.full(n, 6.0), np.full(n, 6.0))
    assert road_of(flat) is None
    s = flat.s_m
    w = 2.0 * math.pi / flat.length_m * 3.0
    z = 4.0 * np.sin(w * s)
    track = Track("loop", xy, np.full(n, 6.0), np.full(n, 6.0), z_m=z,
                  banking_rad=np.full(n, -0.1))
    sigma = 10.0
    damp = math.exp(-0.5 * (sigma * w) ** 2)
    road = road_of(track, sigma)
    dz = 4.0 * w * np.cos(w * s) * damp
    assert np.allclose(np.tan(road.slope_rad), dz, atol=2e-3 * 4.0 * w)
    ddz = -4.0 * w * w * np.sin(w * s) * damp
    assert np.allclose(road.vertical_curvature_1pm, ddz / (1 + dz ** 2) ** 1.5,
                       atol=2e-3 * 4.0 * w * w)
    assert np.allclose(road.banking_rad, -0.1)
    assert np.allclose(vertical_curvature(s, z, flat.length_m, sigma),
                       road.vertical_curvature_1pm)


def _hilly_oval(n: int = 160) -> Track:
    xy = circle(180.0, n) * [1.0, 0.55]
    th = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return Track("hilly", xy, np.full(n, 7.0), np.full(n, 7.0), z_m=6.0 * np.sin(2.0 * th),
                 banking_rad=-0.15 - 0.1 * np.cos(2.0 * th))


@pytest.mark.parametrize("model", ["point-mass", "car"])
def test_mintimes_gradient_on_a_3d_road(model):
    """The adjoint on a 3-D road: its value is the lap time's, and its gradient the
    central differences' (smoothed passes, where the estimate is differentiable)."""
    track = _hilly_oval()
    problem = LineProblem(track, GT, model=model)
    rng = np.random.default_rng(3)
    lo, hi = problem.bounds
    o = np.clip(rng.normal(0.0, 1.5, track.n), lo, hi)
    grad_of = TimeGradient(problem)
    value, _ = grad_of(o)
    ref = lap_time(track.points(o), GT, model=model, road=road_of(track))
    assert value == pytest.approx(ref.time_s, rel=1e-12)
    _, grad = grad_of(o, 0.05)
    for i in rng.choice(track.n, 8, replace=False):
        e = np.zeros(track.n)
        e[i] = 1e-6
        fd = (grad_of(o + e, 0.05)[0] - grad_of(o - e, 0.05)[0]) / 2e-6
        assert grad[i] == pytest.approx(fd, rel=1e-4, abs=1e-7)


def test_mintime_on_a_banked_oval_uses_the_banking():
    """mintime's line on a 3-D track is timed on its road, and the banking (outer edge up)
    makes it faster than the same oval flat; methods still flat refuse a 3-D track."""
    track = _hilly_oval()
    res = optimize(track, GT)
    assert res.time_s == pytest.approx(
        lap_time(res.points, GT, road=road_of(track)).time_s, rel=1e-12)
    flat = optimize(Track("flat", track.xy, track.width_right_m, track.width_left_m), GT)
    assert res.time_s < 0.97 * flat.time_s


@pytest.mark.parametrize("model", ["point-mass", "car"])
def test_the_thesis_linear_method_on_a_3d_road(model):
    """The linear search's incremental windows on a 3-D road give the full passes' figures:
    incremental and full evaluation find the same line, timed on the road, faster than the
    centre line and within 2 % of mintime's (a coordinate search: 1.5 % here, 0.6 % flat)."""
    track = _hilly_oval(80)
    inc = optimize(track, GT, method="linear", model=model)
    full = optimize(track, GT, method="linear", model=model, incremental=False)
    assert np.array_equal(inc.offsets, full.offsets)
    assert inc.time_s == pytest.approx(
        lap_time(inc.points, GT, model=model, road=road_of(track)).time_s, rel=1e-12)
    centre = lap_time(track.xy, GT, model=model, road=road_of(track)).time_s
    assert inc.time_s < centre
    assert inc.time_s == pytest.approx(optimize(track, GT, model=model).time_s, rel=0.02)


def test_the_run_and_report_of_a_banked_track_show_its_road(tmp_path, capsys):
    """optimize on a 3-D track writes its heights and banking into the run's track.csv, the
    plot gets the road's panel and the HTML report the road's chart data (the banking as the
    model reads it); a flat track's report has none."""
    import json
    import re

    from racingline.cli import main
    from racingline.track import write_track

    path = tmp_path / "hilly.csv"
    write_track(path, _hilly_oval())
    run = tmp_path / "run"
    assert main(["optimize", str(path), "--out", str(run), "--no-progress"]) == 0
    assert (run / "plot.png").stat().st_size > 0
    html = tmp_path / "r.html"
    assert main(["report", str(run), "-o", str(html)]) == 0
    data = json.loads(re.search(r"const REPORT = (.*?);</script>", html.read_text(),
                                re.S).group(1))
    bank = np.array(data["road"]["banking_deg"])
    assert len(bank) == len(data["track"]["s_m"])
    assert -25.0 < bank.min() < -14.0 and -6.0 < bank.max() < -2.0
    assert max(data["road"]["z_m"]) == pytest.approx(12.0, abs=0.1)
    flat = tmp_path / "flat"
    assert main(["optimize", "oval", "--out", str(flat), "--no-progress"]) == 0
    assert main(["report", str(flat), "-o", str(tmp_path / "f.html")]) == 0
    text = (tmp_path / "f.html").read_text()
    assert json.loads(re.search(r"const REPORT = (.*?);</script>", text, re.S).group(1))[
        "road"] is None
    capsys.readouterr()


@pytest.mark.parametrize("model", ["point-mass", "car"])
def test_the_nlp_reference_on_a_3d_road(model):
    """The NLP on the hilly, banked oval (the road's terms as constraints; the car model's
    tables read over the load) converges, and mintime's line is within 0.1 % of its line,
    both timed by the passes on the road, from mintime's line and from the centre. Under
    the car model mintime is 0.25 % slower than the NLP's line here (and 0.33 % on the same
    oval flat: this ellipse's long engine-limited corners, not the road; LVMS and Mount
    Panorama are within 0.02 %, bench/bench_3d.py), so its tolerance is 0.5 %."""
    need_module("casadi", "nlp")
    track = _hilly_oval()
    rel = 1e-3 if model == "point-mass" else 5e-3
    mint = optimize(track, GT, model=model)
    ref = optimize(track, GT, method="nlp", init=mint.offsets, model=model)
    assert ref.status == 0 and ref.message.startswith("Solve_Succeeded")
    assert ref.time_s <= mint.time_s
    assert mint.time_s == pytest.approx(ref.time_s, rel=rel)
    flat_start = optimize(track, GT, method="nlp", model=model)
    assert flat_start.time_s == pytest.approx(ref.time_s, rel=rel)


def test_the_car_nlps_speeds_on_a_fixed_3d_line():
    """Every offset pinned: the car model's NLP on the 3-D road has the passes' constraints
    (the lateral force with the banking's share, the tables at the road's load, gravity
    along the path), so its speeds are the passes' on the road and its time their lap's;
    on the flat assumption's constraints they would be several per cent off."""
    need_module("casadi", "nlp")
    from racingline.optimize import nlp

    track = _hilly_oval()
    line = optimize(track, GT, model="car").offsets
    problem = LineProblem(track, GT, model="car")
    object.__setattr__(problem, "pins", tuple((i, float(line[i])) for i in range(problem.n)))
    res = nlp.run(problem, line)
    assert res.status == 0
    on_road = lap_time(track.points(line), GT, model="car", road=road_of(track))
    flat = lap_time(track.points(line), GT, model="car")
    assert np.abs(res.info["v_mps"] - on_road.v_mps).max() < 0.05
    assert res.info["nlp_time_s"] == pytest.approx(on_road.time_s, rel=1e-4)
    assert abs(flat.time_s / on_road.time_s - 1.0) > 0.01


@pytest.mark.parametrize("car", ["av21", "gt"])
def test_the_cars_3d_cornering_limit_is_where_the_grip_runs_out(car):
    """car_corner_limit3 (the tables' piecewise quadratic grip left, solved piece by piece):
    at its w the demand |w (k C + E) + GY| meets s ay_max at the load gn + (kn - k S - k_df)
    w, read by the tables' own interpolation (`ay_max`), with grip to spare just below and
    none just above; its d w / d k is the central difference's; banked, crested and dipped
    vertices, both signs of curvature, two grip scales."""
    env = model_table(Vehicle.preset(car), "car")
    road = Road(np.array([0.0, 0.05, -0.04, 0.02, 0.0]), np.array([0.0, 0.35, -0.2, 0.1, 0.6]),
                np.array([0.0, -0.004, 0.006, 0.0, 0.002])).rows()
    kdf = Vehicle.preset(car).k_downforce
    rng = np.random.default_rng(3)

    def grip_left(w, k, s, i):
        load = road[0, i] + (kdf + road[1, i] - k * road[5, i] - env[E_KDF]) * w
        return s * ay_max(env, load, w)[0] - abs(w * (k * road[4, i] + road[6, i]) + road[2, i])

    checked = 0
    for i in range(road.shape[1]):
        for s in (1.0, 0.8):
            for k in rng.uniform(0.002, 0.06, 6) * rng.choice([-1.0, 1.0], 6):
                w, dwdk = car_corner_limit3(k, s, road[0, i], kdf + road[1, i], env, road, i)
                if not 0.0 < w < np.inf:
                    continue
                checked += 1
                assert abs(grip_left(w, k, s, i)) < 1e-9 * w * abs(k)
                assert grip_left(w * (1 - 1e-6), k, s, i) > 0 > grip_left(w * (1 + 1e-6), k, s, i)
                h = 1e-7 * abs(k)
                up = car_corner_limit3(k + h, s, road[0, i], kdf + road[1, i], env, road, i)[0]
                dn = car_corner_limit3(k - h, s, road[0, i], kdf + road[1, i], env, road, i)[0]
                assert dwdk == pytest.approx((up - dn) / (2 * h), rel=1e-5)
    assert checked >= 40
