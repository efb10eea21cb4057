"""The simulator: the car's physics against analytic figures, the thesis driver's formulas,
determinism, the drive outputs, the Gymnasium environment and the [dynamics] table."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from racingline import InputError, Vehicle
from racingline.circuits import builtin_track
from racingline.cli import main
from racingline.kernels import top_speed2
from racingline.optimize import optimize
from racingline.sim import COLUMNS, drive, dynamics_for, model
from racingline.sim.driver import THESIS_PARAMS, line_plan, thesis_driver
from racingline.vehicle import G

FLAT = np.empty(0)  # the simulator's flat road


def _car(name: str = "gt", **dyn) -> Vehicle:
    v = Vehicle.preset(name)
    return v.replace(dynamics=replace(dynamics_for(v), **dyn)) if dyn else v


@pytest.mark.parametrize("name", ["formula", "gt", "road"])
def test_peak_tyre_force_is_mu_times_load(name):
    """With both axles at their Magic Formula peak slip angle, the lateral force is
    mu (F_zf + F_zr) = mu (m g + downforce): the tyre's peak friction is the vehicle's mu."""
    car = _car(name)
    p, _g, _r, _t = model.car_arrays(car)
    vx, vy = 30.0, 0.0
    L = p[model.LF] + p[model.LR]
    f0, r0 = p[model.M] * G * p[model.LR] / L, p[model.M] * G * p[model.LF] / L
    peak = math.tan(0.5 * math.pi / p[model.TC])
    for _ in range(30):  # the loads (downforce) depend on v^2, the peak slip on the loads
        v2 = vx * vx + vy * vy
        fzf, fzr = model.axle_loads(v2, 0.0, p)
        a_r = peak / (p[model.TBR] * (r0 / fzr) ** p[model.QLS])
        a_f = peak / (p[model.TB] * (f0 / fzf) ** p[model.QLS])
        vy = -vx * math.tan(a_r)  # rear slip angle -a_r: the rear pushes left at its peak
    delta = math.atan2(vy, vx) + a_f  # front slip angle -a_f
    out = np.empty(6)
    model._derivs(vx, vy, 0.0, 0.0, delta, 0.0, 0.0, 0.0, car.mu, True, p, FLAT, out)
    fy = (out[4] + vx * 0.0) * p[model.M] + p[model.KDRAG] * math.sqrt(v2) * vy
    expected = car.mu * (fzf * math.cos(delta) + fzr)
    assert fy == pytest.approx(expected, rel=1e-9)
    assert fzf + fzr == pytest.approx(p[model.M] * G + p[model.KDF] * v2, rel=1e-12)


def test_longitudinal_load_transfer():
    p, *_ = model.car_arrays(_car())
    L = p[model.LF] + p[model.LR]
    f0, r0 = model.axle_loads(400.0, 0.0, p)
    f1, r1 = model.axle_loads(400.0, -8.0, p)  # braking at 8 m/s^2
    assert f1 - f0 == pytest.approx(p[model.M] * 8.0 * p[model.H] / L, rel=1e-12)
    assert f1 + r1 == pytest.approx(f0 + r0, rel=1e-12)


@pytest.mark.parametrize("name", ["formula", "gt", "road"])
def test_cvt_gives_the_estimates_power_and_top_speed(name):
    """In CVT mode on a straight the drive is the optimizer's constant power: the
    acceleration is P / (m v) - k_d v^2 and full throttle ends at the estimate's top speed."""
    car = _car(name, transmission="cvt")
    p, g, rpm, torque = model.car_arrays(car)
    v = 60.0
    st = np.zeros(model.N_STATE)
    st[model.VX] = v
    out = np.empty(6)
    f = model.drive_force(v, st, p, g, rpm, torque, 1.0)
    model._derivs(v, 0.0, 0.0, 0.0, 0.0, f, 0.0, 0.0, car.mu, True, p, FLAT, out)
    assert out[3] == pytest.approx(car.power_per_mass / v - car.k_drag * v * v, rel=1e-12)
    k1, k2 = np.empty(6), np.empty(6)
    for _ in range(150_000):  # 150 s at 1 ms
        model.step(st, p, g, rpm, torque, 1.0, 0.0, car.mu, True, 0.001, k1, k2, FLAT)
    vtop = math.sqrt(top_speed2(car.k_drag, car.power_per_mass))
    assert st[model.VX] == pytest.approx(vtop, rel=2e-3)
    assert abs(st[model.VY]) < 1e-9 and abs(st[model.PSI]) < 1e-9


def test_torque_curve_is_scaled_to_the_vehicles_power():
    car = _car("gt")
    p, g, rpm, torque = model.car_arrays(car)
    fine = np.linspace(rpm[0], rpm[-1], 20001)
    power = np.interp(fine, rpm, torque) * fine * 2 * math.pi / 60
    assert power.max() == pytest.approx(car.power_w, rel=1e-6)


def test_thesis_driver_follows_spec_7():
    """Progress (7.1), throttle (7.2.1) and steering (7.2.2) on a straight line along x."""
    pts = np.column_stack([np.arange(0.0, 200.0, 5.0), np.zeros(40)])
    pts = np.vstack([pts, [[100.0, -50.0]]])  # close the loop far away
    line, sl, v, *_ = line_plan(pts, np.full(len(pts), 20.0))
    prm = np.array([0.5, 10.0, 0.9])
    st = np.zeros(model.N_STATE)
    st[model.X], st[model.Y], st[model.VX] = 12.0, -2.0, 18.0
    ts = np.zeros(3)
    thr, steer = thesis_driver(st, ts, line, sl, v, sl[-1], prm)
    assert ts[0] == 1 and ts[2] == pytest.approx(12.0)  # u passed P_1 (s = 5), one per tick
    assert thr == pytest.approx(math.sqrt((20.0 - 18.0) * 0.5))
    cross = 2.0 / math.hypot(10.0, 2.0)  # unit(v) = x; unit(target - Q) = (10, 2) / |.|
    assert steer == pytest.approx(math.sqrt(cross))
    st[model.VX] = 25.0  # too fast: brake with sqrt of the clamped error
    _, _ = thesis_driver(st, ts, line, sl, v, sl[-1], prm)
    thr, _ = thesis_driver(st, ts, line, sl, v, sl[-1], prm)
    assert thr == -1.0
    assert set(THESIS_PARAMS) == {"k_throttle", "k_target", "plan_grip"}


def test_drive_is_deterministic_and_honest():
    track = builtin_track("oval")
    car = Vehicle.preset("gt")
    line = optimize(track, car).points
    a = drive(track, car, line, laps=2)
    b = drive(track, car, line, laps=2)
    for col in COLUMNS:
        np.testing.assert_array_equal(a.telemetry[col], b.telemetry[col])
    assert a.completed and len(a.lap_times_s) == 2
    assert a.lap_times_s == b.lap_times_s
    # the car is slower than the point mass's estimate, but not absurdly
    assert a.predicted_lap_s < a.lap_times_s[-1] < 1.15 * a.predicted_lap_s
    assert a.max_lateral_error_m < 2.0
    tele = a.telemetry
    assert np.all(np.diff(tele["t_s"]) > 0) and tele["v_mps"].min() > 10.0
    assert set(tele) == set(COLUMNS)


def test_a_plan_that_asks_too_much_runs_wide_not_crashes():
    """Drivers that believe the car has 30 % more grip than it does: the telemetry shows it
    (off the track, or lost), the call returns normally."""
    track = builtin_track("oval")
    car = Vehicle.preset("gt")
    line = optimize(track, car).points
    honest = drive(track, car, line, laps=1)
    greedy = drive(track, car, line, laps=1, plan_vehicle=car.replace(mu=1.3 * car.mu))
    assert greedy.predicted_lap_s < honest.predicted_lap_s
    assert (not greedy.completed) or greedy.max_off_track_m > honest.max_off_track_m + 1.0


def test_drive_rejects_bad_input():
    track = builtin_track("oval")
    car = Vehicle.preset("gt")
    line = track.xy
    with pytest.raises(InputError, match="unknown driver"):
        drive(track, car, line, driver="robot")
    with pytest.raises(InputError, match="unknown parameter 'k_gain'"):
        drive(track, car, line, driver_params={"k_gain": 1.0})
    with pytest.raises(InputError, match="laps"):
        drive(track, car, line, laps=0)
    with pytest.raises(InputError, match="finite"):
        drive(track, car, np.full((10, 2), np.nan))


def test_dynamics_table_overrides_and_errors(tmp_path):
    base = (tmp_path / "base.toml")
    text = "".join(f"{k} = {v!r}\n" if not isinstance(v, str) else f'{k} = "{v}"\n'
                   for k, v in Vehicle.preset("gt").to_dict().items() if k != "dynamics")
    base.write_text(text + "[dynamics]\nwheelbase_m = 2.9\ndrive = \"all\"\n")
    car = Vehicle.load(base)
    assert car.dynamics.wheelbase_m == 2.9 and car.dynamics.drive == "all"
    assert car.dynamics.cg_height_m == dynamics_for(Vehicle.preset("gt")).cg_height_m
    assert car == Vehicle.preset("gt")  # equality is the optimizer's point mass
    for extra, msg in (("wheelbase = 2.9", "unknown key 'wheelbase'"),
                       ("drive = \"six\"", "'drive' must be one of"),
                       ("gear_ratios = [1.0, 2.0]", "must decrease"),
                       ("cg_height_m = \"low\"", "must be a number")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text + "[dynamics]\n" + extra + "\n")
        with pytest.raises(InputError, match=msg):
            Vehicle.load(bad)


def test_cli_drive_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["drive", "oval", "--car", "gt", "--laps", "1", "--out", str(out),
                 "--no-progress"])
    assert code == 0, capsys.readouterr().err
    header = (out / "telemetry.csv").read_text().splitlines()[0].split(",")
    assert header == list(COLUMNS)
    laps = json.loads((out / "laps.json").read_text())
    for key in ("lap_times_s", "best_lap_s", "predicted_lap_s", "max_off_track_m",
                "completed"):
        assert key in laps
    assert laps["completed"] and len(laps["lap_times_s"]) == 1
    assert (out / "drive.png").stat().st_size > 10_000
    assert "predicted" in capsys.readouterr().out
    code = main(["drive", "oval", "--laps", "0", "--out", str(tmp_path / "x"),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--laps" in err
    assert not (tmp_path / "x").exists()


def test_gymnasium_environment():
    import gymnasium as gym  # a dependency of the package
    from gymnasium.utils.env_checker import check_env

    import racingline.sim.env  # noqa: F401 - registers the id

    env = gym.make("racingline/Race-v0", track="oval", car="gt")
    check_env(env.unwrapped, skip_render_check=True)
    o1, _ = env.reset(seed=3, options={"random_start": True})
    o2, _ = env.reset(seed=3, options={"random_start": True})
    np.testing.assert_array_equal(o1, o2)
    total = 0.0
    for _ in range(200):  # 2 s straight on at part throttle: progress is the reward
        _o, r, term, trunc, info = env.step(np.array([0.3, 0.0], dtype=np.float32))
        total += r
    assert 10.0 * 2.0 * 0.9 < total < 60.0
    terminated = False
    for _ in range(2000):  # full lock left at full throttle: off the track
        _o, _r, terminated, _t, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
        if terminated:
            break
    assert terminated and info["off_track_m"] > 0.0
    shown = gym.make("racingline/Race-v0", track="oval", car="road", render_mode="rgb_array")
    shown.reset(seed=0)
    shown.step(np.array([0.5, 0.0], dtype=np.float32))
    frame = shown.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0  # the track and the trace were drawn


def test_cli_drive_video(tmp_path, capsys):
    out = tmp_path / "v"
    code = main(["drive", "oval", "--car", "formula", "--laps", "1", "--video", "--out",
                 str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    from PIL import Image

    with Image.open(out / "drive.gif") as gif:
        assert gif.n_frames > 10


@pytest.mark.parametrize("name", ["formula", "gt", "road"])
def test_car_limit_against_the_point_mass(name):
    """The two models cross-checked: with the estimate's own assumptions (all wheels driven,
    no load transfer, constant power, no yaw inertia term) the simulated car's own limit on a
    line is the point mass's to 2 % (their passes are discretised differently), never faster;
    as it drives by default it is slower, and each effect taken away makes it no slower."""
    from racingline.laptime import lap_time
    from racingline.sim.limit import limit_lap_time_s

    track = builtin_track("club")
    car = Vehicle.preset(name)
    pts = optimize(track, car).points
    pred = lap_time(pts, car).time_s
    matched = _car(name, cg_height_m=1e-6, drive="all", transmission="cvt",
                   cornering_drag="none")
    t_matched = limit_lap_time_s(pts, matched, yaw=False)
    assert pred * (1 - 1e-3) <= t_matched <= pred * 1.02
    t_car = limit_lap_time_s(pts, car)
    assert t_car > t_matched
    assert limit_lap_time_s(pts, _car(name, drive="all")) <= t_car + 1e-9
    assert limit_lap_time_s(pts, _car(name, transmission="cvt")) <= t_car + 1e-3
