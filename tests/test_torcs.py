"""racingline in TORCS (issue 5): the car's figures from its XML, the track export against
TORCS's own length, the results parsing, and real headless races.

The races need TORCS (`apt-get install torcs libplib-dev`, which .ci/run does) and the robot
headers, which `racingline torcs setup` fetches; without what a test needs, it skips with the
reason, and under CI (CI=true) it fails instead (`torcs_helpers`).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest
import torcs_helpers
from torcs_helpers import need_torcs, set_up_torcs

from racingline.cli import main
from racingline.errors import InputError
from racingline.torcs.install import DATADIR


@pytest.fixture(scope="module")
def torcs():
    """TORCS with racingline's robot built (skips, or fails under CI, where a piece is
    missing)."""
    return set_up_torcs()


def test_car_figures_follow_simuv2():
    need_torcs(build=False)
    from racingline.torcs.car import torcs_car

    car = torcs_car(DATADIR, "car1-trb1")
    v = car.vehicle
    text = (DATADIR / "cars" / "car1-trb1" / "car1-trb1.xml").read_text()

    def val(name):
        return float(re.search(rf'name="{name}"[^>]*val="([\d.]+)"', text).group(1))

    assert v.mass_kg == pytest.approx(val("mass") + val("initial fuel"))
    # simuv2's load sensitivity: under its operating load (1.2 x the static load) a tyre grips
    # more than its mu, so at low speed the fit's mu is above the tyres' 1.6
    assert 1.6 < v.mu < 1.6 * 1.6
    # body drag 0.645 Cx A is part of the drag: rho S c_d / 2 >= 0.645 Cx A
    rho = 1.2041
    assert rho * v.frontal_area_m2 * v.drag_coefficient / 2 > 0.645 * val("Cx") * val(
        "front area")
    # the power: below the torque curve's peak power, above it times 0.85
    assert 0.85 * 483 * 8000 * 2 * math.pi / 60 / 1000 < v.power_kw < 483 * 8000 * 2 * math.pi \
        / 60 / 1000
    assert len(car.notes) == 6 and all("=" in n for n in car.notes)
    with pytest.raises(InputError, match="unknown TORCS car"):
        torcs_car(DATADIR, "no-such-car")


def test_car_grip_fit_matches_the_four_tyres():
    """The point mass's grip mu (m g + rho S c_df v^2 / 2) against the four tyres' largest
    forces written out here from wheel.cpp for car1-ow1 (load factors 0.8 and 1.6, operating
    load 1.2 x the static load without fuel, camber), within 4 % from 15 to 75 m/s, while
    the tyres' own mu with the full downforce is 12 % off at 75 m/s."""
    need_torcs(build=False)
    from racingline.torcs.car import torcs_car

    v = torcs_car(DATADIR, "car1-ow1").vehicle
    from racingline.torcs import car as car_mod

    params = car_mod._read_params(DATADIR / "cars" / "car1-ow1" / "car1-ow1.xml")
    rho, g = 1.2041, 9.81
    m_dry = float(params["Car"]["mass"])
    m = m_dry + float(params["Car"]["initial fuel"])
    front = float(params["Car"]["front-rear weight repartition"])
    camber = {axle: 1.0 + 0.05 * math.sin(-math.radians(float(params[w]["camber"])) * 18)
              for axle, w in ((0, "Front Right Wheel"), (1, "Rear Right Wheel"))}
    hm = 2 * math.exp(-3 * (1.5 * sum(float(params[w]["ride height"]) / 1000 for w in
                                      ("Front Right Wheel", "Front Left Wheel",
                                       "Rear Right Wheel", "Rear Left Wheel"))) ** 4)
    xf = float(params["Front Axle"]["xpos"])
    xr = float(params["Rear Axle"]["xpos"])
    axle_down = [float(params["Aerodynamics"]["front Clift"]) * hm,
                 float(params["Aerodynamics"]["rear Clift"]) * hm]
    for wing in ("Front Wing", "Rear Wing"):
        k = 4 * 1.23 * float(params[wing]["area"]) * math.sin(math.radians(
            float(params[wing]["angle"])))
        share = min(1.0, max(0.0, (float(params[wing]["xpos"]) - xr) / (xf - xr)))
        axle_down[0] += k * share
        axle_down[1] += k * (1 - share)
    for speed in (15.0, 30.0, 50.0, 75.0):
        tyres = 0.0
        for axle, share in ((0, front), (1, 1 - front)):
            fz = m * g * share / 2 + axle_down[axle] * speed ** 2 / 2
            f_op = 1.2 * m_dry * g * share / 2
            mu = 1.6 * (0.8 + 0.8 * math.exp(math.log(0.2 / 0.8) * fz / f_op))
            tyres += 2 * mu * fz * camber[axle]
        point = v.mu * (m * g + rho * v.frontal_area_m2 * v.downforce_coefficient
                        * speed ** 2 / 2)
        assert point == pytest.approx(tyres, rel=0.04), speed
        naive = 1.6 * (m * g + sum(axle_down) * speed ** 2)
    assert naive > 1.12 * tyres


def test_race_setup_stiffens_the_springs_within_their_range(tmp_path):
    """racingline's setup: every suspension spring twice as stiff, at most its range's
    maximum (car1-trb1's 5500 lbs/in -> its maximum 10000; car1-ow1's 2000 and 3000 -> 4000
    and 6000), written as a params file that reads back."""
    need_torcs(build=False)
    from racingline.torcs import car as car_mod

    for name, want in (("car1-trb1", {"Front": 10000.0, "Rear": 10000.0}),
                       ("car1-ow1", {"Front": 4000.0, "Rear": 6000.0})):
        path = tmp_path / f"{name}.xml"
        path.write_text(car_mod.race_setup(DATADIR, name))
        got = car_mod._read_params(path)
        springs = {sec: float(vals["spring"]) for sec, vals in got.items()}
        assert len(springs) == 4
        for sec, val in springs.items():
            assert val == want[sec.split()[0]], (name, sec)
    with pytest.raises(InputError, match="unknown TORCS car"):
        car_mod.race_setup(DATADIR, "no-such-car")



def test_wing_setup_within_range_and_in_the_point_mass(tmp_path, torcs):
    """A wing setup: the params file carries the angles clamped to the car's ranges, the point
    mass of that setup has more downforce and drag with more wing, and `choose_wings` keeps
    the car's front/rear balance (sin front / sin rear) within the ranges."""
    from racingline.torcs import car as car_mod
    from racingline.torcs.calibration import choose_wings
    from racingline.torcs.plan import SPACING_M
    from racingline.torcs.tracks import export_track

    (flo, f0, fhi), (rlo, r0, rhi) = car_mod.wing_ranges(DATADIR, "car1-ow1")
    assert (flo, f0, fhi, rlo, r0, rhi) == (0, 13, 25, 0, 10, 35)
    path = tmp_path / "setup.xml"
    path.write_text(car_mod.race_setup(DATADIR, "car1-ow1", 2.0, (30.0, 20.0)))
    got = car_mod._read_params(path)
    assert float(got["Front Wing"]["angle"]) == 25.0  # clamped to the range
    assert float(got["Rear Wing"]["angle"]) == 20.0
    base = car_mod.torcs_car(DATADIR, "car1-ow1").vehicle
    more = car_mod.torcs_car(DATADIR, "car1-ow1", (25.0, 20.0)).vehicle
    assert more.drag_coefficient > base.drag_coefficient
    assert more.mu * more.downforce_coefficient > base.mu * base.downforce_coefficient
    track = export_track(torcs, "g-track-1").resample(SPACING_M)
    wings = choose_wings(torcs, track, "car1-ow1")
    assert wings is not None and flo <= wings[0] <= fhi and rlo <= wings[1] <= rhi
    ratio = math.sin(math.radians(wings[0])) / math.sin(math.radians(wings[1]))
    assert ratio == pytest.approx(math.sin(math.radians(f0)) / math.sin(math.radians(r0)),
                                  rel=0.02)

def test_export_matches_torcs_track_length(torcs):
    from racingline.torcs.tracks import export_track

    track = export_track(torcs, "g-track-1")
    # TORCS reports g-track-1 as 2057 m (its race distance per lap)
    assert track.length_m == pytest.approx(2057.0, abs=3.0)
    assert track.closed and (track.width_m > 5).all()
    assert track.mu_scale is not None and (track.mu_scale > 0.5).all()
    with pytest.raises(InputError, match="unknown TORCS track"):
        export_track(torcs, "no-such-track")


def test_export_heights_find_g_track_3s_jump(torcs):
    """The exported heights carry g-track-3's jump: a crest a car leaves the road on at about
    35-40 m/s (the speed at which the robot landed with damage before the cap), and the
    plan's speed there is capped below that."""
    import numpy as np

    from racingline.torcs.car import torcs_car
    from racingline.torcs.elevation import vertical_curvature
    from racingline.torcs.plan import SPACING_M, plan_line, resample_heights
    from racingline.torcs.tracks import export_track, track_heights

    track = export_track(torcs, "g-track-3")
    edges = track_heights(torcs, "g-track-3")
    assert edges.shape == (track.n, 2) and 10.0 < np.ptp(edges) < 40.0
    z = edges.mean(axis=1)
    # the track itself is 3-D: the centre's height and the banking, the rise across its width
    assert np.allclose(track.z_m, z, atol=0.01)  # TORCS adds a few mm of roughness
    assert np.allclose(np.tan(track.banking_rad) * track.width_m, edges[:, 1] - edges[:, 0],
                       atol=1e-3)
    assert np.abs(track.banking_rad).max() > 0.01
    kz = vertical_curvature(track.s_m, z, track.length_m)
    crest = (track.s_m > 740) & (track.s_m < 770)
    v_air = math.sqrt(9.81 / -kz[crest].min())
    assert 25.0 < v_air < 40.0
    car = torcs_car(torcs.datadir, "car1-trb1").vehicle
    res = track.resample(SPACING_M)
    zr = resample_heights(track, edges, res)
    assert zr.shape == (res.n, 2)
    flat, capped = plan_line(res, car, 0.9), plan_line(res, car, 0.9, z_m=zr)
    top = int(np.argmin(np.abs(res.s_m - track.s_m[crest][np.argmin(kz[crest])])))
    # its downforce holds the car down a little longer
    v_off = math.sqrt(9.81 / (-kz[crest].min() - car.k_downforce))
    assert flat.v_mps[top] > v_off > capped.v_mps[top]
    assert capped.estimate_s > flat.estimate_s


def test_robot_index_and_errors(torcs):
    from racingline.torcs.run import robot_index

    assert robot_index(DATADIR, "inferno", "car1-trb1") == 3
    with pytest.raises(InputError, match="unknown TORCS robot"):
        robot_index(DATADIR, "nobody", "car1-trb1")
    with pytest.raises(InputError, match="has no driver for the car"):
        robot_index(DATADIR, "inferno", "no-such-car")


def test_a_real_race_against_a_robot(torcs, capsys):
    """racingline's robot on its calibrated line and bt, each in a headless 3-lap race on
    g-track-1: racingline completes every lap without damage, inside the edges, and laps
    faster than bt, and faster than inferno's best lap there (the facts: bt 41.852 s, inferno
    40.958 s)."""
    code = main(["torcs", "race", "g-track-1", "--vs", "bt", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    res = json.loads(out)
    rows = {r["driver"]: r for r in res["rows"]}
    ours, bt = rows["racingline"], rows["bt"]
    assert ours["laps"] == 3 and ours["damage"] == 0
    assert bt["laps"] == 3 and 40.0 < bt["best_lap_s"] < 43.0
    assert ours["best_lap_s"] < bt["best_lap_s"]
    assert ours["best_lap_s"] < 40.958
    chosen = [c for c in res["calibration"] if c["clean"]]
    assert chosen and res["grip"] in [c["grip"] for c in chosen]
    assert res["best_lap_s"]["racingline"] == ours["best_lap_s"]
    # planned with the car's own model (the default), calibrated in at most 12 test races;
    # the raced lap within 6 % of the plan's estimate (measured +0.93 % at grip 0.729 in 10
    # test races, the fastest clean test the car follows: at 0.90 TORCS's car leaves the
    # corners slower than the car model, +3.57 %, see docs/torcs.md; the point mass's plan
    # was 7.8 % under it after 72 test races)
    assert res["model"] == "car" and res["test_races"] == len(res["calibration"]) <= 12
    assert res["estimate_s"] < ours["best_lap_s"] < 1.06 * res["estimate_s"]


def test_car_calibration_by_test_laps(torcs, tmp_path):
    """`torcs car --calibrate`: the grip factor of the fastest clean test of the scan (and
    its setup) lands in the vehicle file, mu and downforce scaled by it together, and so do
    the power and drag identified from its laps."""
    from racingline.torcs.calibration import DEFAULT_SETTINGS
    from racingline.torcs.car import torcs_car
    from racingline.vehicle import Vehicle

    out = tmp_path / "car.toml"
    assert main(["torcs", "car", "car1-trb1", "--calibrate", "g-track-1", "--out",
                 str(out)]) == 0
    text = out.read_text()
    m = re.search(r"calibrated on g-track-1: grip x([\d.]+) .*springs x([\d.]+)", text)
    assert m, text
    grip = float(m.group(1))
    scan = DEFAULT_SETTINGS.grip_scan
    assert min(scan) <= grip <= max(scan)
    base = torcs_car(DATADIR, "car1-trb1").vehicle
    got = Vehicle.load(out)
    assert got.mu == pytest.approx(base.mu * grip, rel=2e-3)
    assert got.downforce_coefficient == pytest.approx(base.downforce_coefficient * grip,
                                                      rel=2e-3)
    # power and drag identified from those laps' full-throttle samples, or kept where too few
    m = re.search(r"identified from \d+ full-throttle samples.*?P ([\d.]+) kW", text)
    if m:
        assert got.power_kw == pytest.approx(float(m.group(1)), abs=0.06)
        assert 0.5 * base.power_kw <= got.power_kw <= 1.2 * base.power_kw
        assert got.drag_coefficient != base.drag_coefficient
    else:
        assert got.power_kw == pytest.approx(base.power_kw)


def test_the_grip_factor_reaches_the_car_model():
    """plan.at_grip scales the car model's own tyre friction (Dynamics.tyre_mu) with the
    point mass's mu and downforce, so a calibration's grip factor moves the car model's plan
    (the envelope reads tyre_mu, not mu, where the TORCS car has one); the point mass's
    figures are Vehicle.at_grip's, bit for bit."""
    need_torcs(build=False)
    import numpy as np

    from racingline.laptime import lap_time
    from racingline.torcs.car import torcs_car
    from racingline.torcs.plan import at_grip, plan_line
    from racingline.track import Track

    v = torcs_car(DATADIR, "car1-trb1").vehicle
    d = v.dynamics
    low = at_grip(v, 0.9)
    assert low.dynamics.tyre_mu == pytest.approx(0.9 * d.tyre_mu)
    assert low.dynamics.aero_downforce_coefficient == d.aero_downforce_coefficient
    assert (low.mu, low.downforce_coefficient) == (v.at_grip(0.9).mu,
                                                   v.at_grip(0.9).downforce_coefficient)
    a = np.linspace(0.0, 2.0 * math.pi, 160, endpoint=False)
    ring = Track("ring", np.column_stack([120.0 * np.cos(a), 80.0 * np.sin(a)]),
                 np.full(160, 6.0), np.full(160, 6.0))
    t = {g: plan_line(ring, v, g, model="car").estimate_s for g in (0.9, 1.0)}
    assert t[0.9] > 1.02 * t[1.0]  # about 1/sqrt(0.9) slower in the bends
    pm = plan_line(ring, v, 0.9, model="point-mass")
    assert pm.model == "point-mass"
    assert pm.estimate_s == lap_time(pm.points, v.at_grip(0.9)).time_s


def test_races_are_deterministic(torcs):
    from racingline.torcs.run import run_race

    a = run_race(torcs, "g-track-1", "bt", "car1-trb1", laps=1)
    b = run_race(torcs, "g-track-1", "bt", "car1-trb1", laps=1)
    assert a.time_s == b.time_s and a.time_s is not None


def test_robot_gives_up_past_its_time_limit(torcs, tmp_path):
    """A line planned at walking pace cannot finish in the time given
    (RACINGLINE_MAX_TIME_S): the robot stops the race there instead of TORCS running until
    the laps are done, and the race reads as not completed, from the robot's log."""
    import numpy as np

    from racingline.csvfile import write_table
    from racingline.torcs.run import run_race
    from racingline.torcs.tracks import export_track

    track = export_track(torcs, "g-track-1").resample(5.0)
    line = tmp_path / "line.csv"
    write_table(line, {"x_m": track.xy[:, 0], "y_m": track.xy[:, 1],
                       "v_mps": np.full(track.n, 2.0)}, fmt="%.4f")
    res = run_race(torcs, "g-track-1", "racingline", "car1-trb1", laps=1, line_csv=line,
                   env={"RACINGLINE_MAX_TIME_S": "30"})
    assert res.laps == 0 and res.best_lap_s is None
    assert res.telemetry is not None and 29.0 < res.telemetry["t_s"][-1] <= 30.2
    assert res.telemetry["v_mps"].max() < 5.0


def test_cli_errors(torcs, capsys, tmp_path):
    code = main(["torcs", "race", "no-such-track", "--vs", ""])
    err = capsys.readouterr().err
    assert code == 2 and "unknown TORCS track" in err
    code = main(["torcs", "race", "g-track-1", "--vs", "nobody"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown TORCS robot 'nobody'" in err
    code = main(["torcs", "race", "g-track-1", "--vs", "", "--model", "pointmass"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "--model: expected point-mass or car, got 'pointmass'" in err
    out = tmp_path / "car.toml"
    assert main(["torcs", "car", "car1-trb1", "--out", str(out)]) == 0
    from racingline.vehicle import Vehicle

    v = Vehicle.load(out)
    assert v.name == "car1-trb1" and v.mass_kg == pytest.approx(1244.0)
    assert Path(out).read_text().startswith("# from TORCS car car1-trb1")


def test_identify_power_and_drag_from_synthetic_telemetry():
    """m a = P / v - k v^2 sampled at full throttle (with shifts and a corner to leave out) is
    fitted back to P and k; too few samples give None."""
    import numpy as np

    from racingline.torcs.car import identify_power_drag
    from racingline.vehicle import Vehicle

    car = Vehicle("t", 1.9, 1200.0, 1.5, 300.0, 2.0, 0.5, 0.5)
    p_w, k = 300e3, 0.6
    v = np.linspace(26.0, 70.0, 400)
    ax = (p_w / v - k * v * v) / car.mass_kg
    gear = np.repeat([3, 4, 5, 6], 100)
    tele = {"t_s": np.linspace(6, 46, 400), "v_mps": v, "ax_mps2": ax, "gear": gear,
            "throttle": np.ones(400), "brake": np.zeros(400), "ay_mps2": np.zeros(400)}
    tele["ay_mps2"][150:170] = 9.0  # a corner: left out
    tele["ax_mps2"][150:170] = -3.0
    got = identify_power_drag(tele, car)
    assert got is not None and got.samples < 400 - 20
    assert got.power_kw == pytest.approx(300.0, rel=1e-6)
    assert got.drag_n_per_v2 == pytest.approx(0.6, rel=1e-6)
    assert got.vehicle(car).drag_coefficient == pytest.approx(2 * 0.6 / (1.2041 * 2.0))
    short = {key: val[:20] for key, val in tele.items()}
    assert identify_power_drag(short, car) is None


def test_identify_takes_the_hills_out():
    """On a road going up and down, the measured a_x carries -g dz/ds: a fit without the
    slope is biased, with it exact."""
    import numpy as np

    from racingline.torcs.car import identify_power_drag
    from racingline.vehicle import G, Vehicle

    car = Vehicle("t", 1.9, 1200.0, 1.5, 300.0, 2.0, 0.5, 0.5)
    v = np.linspace(26.0, 70.0, 400)
    slope = 0.05 * np.sin(np.linspace(0.0, 3.0, 400))  # up to 5 %, mostly uphill
    ax = (300e3 / v - 0.6 * v * v) / car.mass_kg - G * slope
    tele = {"t_s": np.linspace(6, 46, 400), "v_mps": v, "ax_mps2": ax,
            "gear": np.repeat([3, 4, 5, 6], 100), "throttle": np.ones(400),
            "brake": np.zeros(400), "ay_mps2": np.zeros(400)}
    fair = identify_power_drag(tele, car, slope=slope)
    assert fair.power_kw == pytest.approx(300.0, rel=1e-6)
    assert fair.drag_n_per_v2 == pytest.approx(0.6, rel=1e-6)
    blind = identify_power_drag(tele, car)  # the climbs read as drag
    assert blind.power_kw < 295.0 and blind.drag_n_per_v2 > 0.65


def test_trouble_spots_tell_knocks_on_the_line_from_slides():
    """A knock (damage) with the car on its line is the road's (a dip, a bump): it is
    returned with its speed, for a speed cap; a knock or an edge off the line is a spot for
    the grip map."""
    import numpy as np

    from racingline.torcs.calibration import trouble_spots
    from racingline.torcs.run import RaceResult
    from racingline.track import Track

    a = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False)
    xy = np.column_stack([200.0 * np.cos(a), 200.0 * np.sin(a)])
    track = Track("ring", xy, np.full(400, 6.0), np.full(400, 6.0))
    n = 400
    tele = {"t_s": np.linspace(0.0, 40.0, n), "x_m": xy[:, 0], "y_m": xy[:, 1],
            "v_mps": np.full(n, 30.0), "damage": np.zeros(n), "edge_m": np.full(n, 3.0),
            "lateral_error_m": np.zeros(n)}
    tele["v_mps"][100] = 41.0
    tele["damage"][100:] += 5.0  # on the line: a dip
    tele["lateral_error_m"][250:260] = 1.5  # a slide, with a knock in it
    tele["damage"][255:] += 3.0
    tele["edge_m"][300:305] = 0.1  # near an edge
    res = RaceResult("racingline", "car", "ring", 1, 40.0, 40.0, 8.0, 41.0, telemetry=tele)
    spots, knocks, v = trouble_spots(res, track)
    assert list(knocks) == [100] and list(v) == [41.0]
    assert list(spots) == [250, 300]


def test_slip_feed_forward_holds_a_fast_sweeper(torcs, tmp_path):
    """The steering's slip-angle feed-forward (K_AY): car1-ow1 in e-track-4's fast sweepers
    (above 70 m/s and 30 m/s^2) stays nearer its line than without it, and laps faster,
    with the same line and speeds."""
    import numpy as np

    from racingline.torcs import plan as R
    from racingline.torcs.car import race_setup, torcs_car
    from racingline.torcs.run import run_race
    from racingline.torcs.tracks import export_track

    track = export_track(torcs, "e-track-4").resample(R.SPACING_M)
    plan = R.plan_line(track, torcs_car(torcs.datadir, "car1-ow1").vehicle, 0.94)
    R.write_plan(tmp_path / "line.csv", plan)
    (tmp_path / "setup.xml").write_text(race_setup(torcs.datadir, "car1-ow1"))
    out = {}
    for gains in ("K_AY=0", ""):
        res = run_race(torcs, "e-track-4", "racingline", "car1-ow1", laps=2,
                       line_csv=tmp_path / "line.csv",
                       env={"RACINGLINE_GAINS": gains,
                            "RACINGLINE_SETUP": str(tmp_path / "setup.xml")})
        tele = res.telemetry
        fast = (tele["lap"] >= 2) & (tele["v_mps"] > 70.0) & (np.abs(tele["ay_mps2"]) > 30.0)
        assert fast.sum() > 100
        out[gains] = (res.lap_times_s[1],
                      float(np.percentile(np.abs(tele["lateral_error_m"][fast]), 95)))
    (lap0, off0), (lap, off) = out["K_AY=0"], out[""]
    assert off < 0.8 * off0
    assert lap < lap0 - 1.0


def test_wings_raced_against_the_cars_own(monkeypatch):
    """test_wings keeps the point mass's wings unless the car's own lap clean and faster
    than any lap with them, clean or not."""
    from racingline.torcs import calibration as C
    from racingline.torcs import plan as P
    from racingline.torcs.run import RaceResult

    laps = {}  # (wings, grip) -> (best lap, damage)

    class Car:
        vehicle = None

    monkeypatch.setattr(C, "torcs_car", lambda datadir, car, wings=None: Car())
    monkeypatch.setattr(C, "plan_line", lambda track, vehicle, grip, wings_deg=None, **k:
                        P.Plan(grip, None, None, 60.0, wings_deg=wings_deg))
    monkeypatch.setattr(P, "drive_plan", lambda torcs, name, car, plan, n, springs: RaceResult(
        "racingline", car, name, n, laps[plan.wings_deg, plan.grip][0], 180.0,
        laps[plan.wings_deg, plan.grip][1], 80.0))

    class Torcs:
        datadir = None

    w = (17.0, 13.0)
    cases = [  # the choice's laps, the own's, which is kept
        ({0.88: (61.0, 0), 0.94: (60.5, 0)}, {0.88: (60.0, 0), 0.94: (60.8, 0)}, None),
        ({0.88: (61.0, 0), 0.94: (60.5, 0)}, {0.88: (60.7, 0), 0.94: (59.0, 5)}, w),
        ({0.88: (61.0, 3), 0.94: (59.5, 3)}, {0.88: (60.0, 0), 0.94: (60.8, 0)}, w),
        ({0.88: (61.0, 3), 0.94: (60.5, 3)}, {0.88: (60.0, 0), 0.94: (60.8, 0)}, None),
        ({0.88: (61.0, 3), 0.94: (60.5, 3)}, {0.88: (58.0, 2), 0.94: (57.8, 1)}, w),
    ]
    for chosen, own, keep in cases:
        laps.clear()
        laps.update({(w, g): v for g, v in chosen.items()})
        laps.update({(None, g): v for g, v in own.items()})
        kept, tests = C.test_wings(Torcs(), "t", None, "car", w, laps=3)
        assert kept == keep and len(tests) == 4
    # the settings' test grips are the ones raced
    laps.clear()
    laps.update({(w, 0.8): (61.0, 0), (None, 0.8): (60.0, 0)})
    kept, tests = C.test_wings(Torcs(), "t", None, "car", w, laps=3,
                               settings=C.CalibrationSettings(wing_test_grips=(0.8,)))
    assert kept is None and [t.grip for t in tests] == [0.8, 0.8]


def test_high_learning_chains_where_the_scan_is_clean_only_low(monkeypatch):
    """race() learns grip maps from above the best clean scan grip, and where that grip is
    below the settings' learn_high also from those grips, over the road's heights without the
    global caps (ole-road-1): the fastest clean chain is the race. Other settings given to
    race() are the ones the scan and the chains use."""
    import dataclasses

    import numpy as np

    from racingline.torcs import calibration as C
    from racingline.torcs import plan as P
    from racingline.torcs import race as R
    from racingline.torcs.run import RaceResult
    from racingline.track import Track
    from racingline.vehicle import Vehicle

    a = np.linspace(0.0, 2.0 * math.pi, 200, endpoint=False)
    track = Track("ring", np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)]),
                  np.full(200, 6.0), np.full(200, 6.0))
    car = Vehicle.preset("gt")
    default = C.DEFAULT_SETTINGS

    def result(lap: float, damage: float = 0.0) -> RaceResult:
        return RaceResult("racingline", "car", "ring", 3, lap, 3 * lap, damage, 80.0)

    def run(top: float, laps_by_start: dict[float, float], settings=default):
        chains, scans = [], []
        scan = P.Plan(top, None, None, 60.0, profile="caps")
        res = result(62.0)
        tests = [P.Test(top, res, True, "clean", 2.0, P.MARGIN_M, None, "caps")]

        def calibrate(*a, settings, **k):
            scans.append(settings)
            return scan, res, tests

        monkeypatch.setattr(R, "calibrate", calibrate)

        def learn(torcs, name, track, vehicle, grip, laps, rounds, profile, **k):
            chains.append((round(grip, 3), profile, rounds))
            own = result(laps_by_start.get(round(grip, 3), 61.5))
            return P.Plan(grip, None, None, 60.0, profile=profile), own, []

        monkeypatch.setattr(C, "learn_grip", learn)
        table = R.race(None, "ring", track, car, vs=(), heights=np.zeros(track.n),
                       wings=None, settings=settings)
        assert scans == [settings]
        return chains, table

    chains, table = run(0.94, {})
    assert chains == [(0.978, "caps", default.learn_rounds),
                      (1.053, "caps", default.learn_rounds)]
    assert table.racingline.best_lap_s == 61.5
    chains, table = run(0.76, {0.88: 60.5, 0.94: 59.8})
    assert chains[2:] == [(0.88, "road", default.learn_high_rounds),
                          (0.94, "road", default.learn_high_rounds)]
    assert table.racingline.best_lap_s == 59.8 and table.profile == "road"
    mine = dataclasses.replace(default, learn_above=(1.1,), learn_high=(0.8,),
                               learn_rounds=3, learn_high_rounds=5)
    chains, table = run(0.76, {0.8: 59.0}, mine)
    assert chains == [(0.836, "caps", 3), (0.8, "road", 5)]
    assert table.racingline.best_lap_s == 59.0


def test_a_torcs_crash_is_an_unclean_test(monkeypatch):
    """A test race whose TORCS process crashes is judged not clean (no lap), so the
    calibration goes on; any other error still ends it."""
    from racingline.torcs import plan as P

    plan = P.Plan(0.9, None, None, 60.0)

    def crash(*a, **k):
        raise InputError("TORCS exited with -11 on alpine-2 ()")

    monkeypatch.setattr(P, "drive_plan", crash)
    test = P.run_test(None, "alpine-2", "car1-trb1", plan, 3)
    assert not test.clean and test.result.laps == 0 and test.result.best_lap_s is None
    assert test.why.startswith("TORCS crashed")

    def other(*a, **k):
        raise InputError("unknown TORCS track 'x'")

    monkeypatch.setattr(P, "drive_plan", other)
    with pytest.raises(InputError, match="unknown TORCS track"):
        P.run_test(None, "x", "car1-trb1", plan, 3)


def test_race_picks_the_models_calibration(monkeypatch):
    """race() plans with the car model by default and calibrates with CAR_SETTINGS, whose
    worst case is at most 12 test races (the wing test, the scan, its lower grips, the
    learning chain); model="point-mass" keeps DEFAULT_SETTINGS, the point mass's; a given
    settings' model is replaced by the model asked for."""
    import dataclasses

    import numpy as np

    from racingline.torcs import calibration as C
    from racingline.torcs import plan as P
    from racingline.torcs import race as R
    from racingline.torcs.run import RaceResult
    from racingline.track import Track
    from racingline.vehicle import Vehicle

    car = C.CAR_SETTINGS
    assert car.model == "car" and C.DEFAULT_SETTINGS.model == "point-mass"
    per_grip = len(car.margins_m) * len(car.setups) * len(car.profiles)
    worst = (2 * len(car.wing_test_grips) + per_grip * (len(car.grip_scan) + car.lower_times)
             + car.learn_rounds * len(car.learn_above) + car.learn_high_rounds * len(
                 car.learn_high))
    assert worst <= 12
    a = np.linspace(0.0, 2.0 * math.pi, 200, endpoint=False)
    track = Track("ring", np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)]),
                  np.full(200, 6.0), np.full(200, 6.0))
    seen = []
    res = RaceResult("racingline", "car", "ring", 3, 60.0, 180.0, 0.0, 80.0)

    def calibrate(*a, settings, **k):
        seen.append(settings)
        return P.Plan(0.9, None, None, 59.0, profile="caps", model=settings.model), res, [
            P.Test(0.9, res, True, "clean", 2.0, P.MARGIN_M, None, "caps")]

    monkeypatch.setattr(R, "calibrate", calibrate)
    monkeypatch.setattr(C, "learn_grip", lambda *a, **k: (
        P.Plan(0.93, None, None, 59.0, profile="caps"), res, []))
    for kwargs, want in (({}, car), ({"model": "point-mass"}, C.DEFAULT_SETTINGS),
                         ({"settings": C.DEFAULT_SETTINGS, "model": "car"},
                          dataclasses.replace(C.DEFAULT_SETTINGS, model="car"))):
        seen.clear()
        table = R.race(None, "ring", track, Vehicle.preset("gt"), vs=(), wings=None,
                       heights=np.zeros(track.n), **kwargs)
        assert seen == [want] and table.model == want.model
        assert table.to_json()["model"] == want.model
    with pytest.raises(InputError, match="--model: expected point-mass or car"):
        R.race(None, "ring", track, Vehicle.preset("gt"), vs=(), model="car-model")


def test_a_missing_build_dependency_skips_outside_ci_and_fails_under_it(monkeypatch,
                                                                        tmp_path):
    """The TORCS tests' rule (`torcs_helpers`): with TORCS but without plib's headers (or make,
    or the downloaded robot headers), a test that races skips with the reason outside CI and
    fails under CI=true, before the robot's build is tried; one that only reads TORCS's data
    goes on. The machine's own installation does not matter: every path is made here."""
    from racingline.torcs import install

    libdir, datadir, cache = tmp_path / "lib", tmp_path / "data", tmp_path / "cache"
    (datadir / "tracks").mkdir(parents=True)
    libdir.mkdir()
    (libdir / "torcs-bin").touch()
    plib = tmp_path / "plib" / "sg.h"
    plib.parent.mkdir()
    plib.touch()
    (cache / "torcs" / "include").mkdir(parents=True)
    (cache / "torcs" / "include" / ".complete").touch()
    monkeypatch.setattr(install, "SYSTEM_LIBDIR", libdir)
    monkeypatch.setattr(install, "DATADIR", datadir)
    monkeypatch.setattr(install, "PLIB_HEADER", plib)
    monkeypatch.setenv("RACINGLINE_CACHE", str(cache))
    monkeypatch.setattr(install.shutil, "which", lambda name: f"/usr/bin/{name}")
    monkeypatch.setattr(install, "setup", lambda progress=True: pytest.fail("built"))

    def outcome(build: bool = True) -> str:
        try:
            torcs_helpers.need_torcs(build)
        except pytest.skip.Exception as err:
            return f"skip: {err}"
        except pytest.fail.Exception as err:
            return f"fail: {err}"
        return "go on"

    for ci in (None, "false", "true"):
        if ci is None:
            monkeypatch.delenv("CI", raising=False)
        else:
            monkeypatch.setenv("CI", ci)
        assert outcome() == "go on"
    plib.unlink()  # TORCS without plib's headers
    monkeypatch.delenv("CI", raising=False)
    assert outcome().startswith("skip: plib's headers are missing") and str(plib) in outcome()
    assert outcome(build=False) == "go on"
    with pytest.raises(pytest.skip.Exception, match="plib's headers are missing"):
        set_up_torcs()  # the fixture skips before it builds
    monkeypatch.setenv("CI", "false")
    assert outcome().startswith("skip: plib's headers are missing")
    monkeypatch.setenv("CI", "true")
    assert outcome().startswith("fail: plib's headers are missing")
    with pytest.raises(pytest.fail.Exception, match="plib's headers are missing"):
        set_up_torcs()
    plib.touch()
    monkeypatch.delenv("CI")
    monkeypatch.setattr(install.shutil, "which",
                        lambda name: None if name == "make" else f"/usr/bin/{name}")
    assert outcome().startswith("skip: make and a C++ compiler are needed")
    monkeypatch.setattr(install.shutil, "which", lambda name: f"/usr/bin/{name}")
    (cache / "torcs" / "include" / ".complete").unlink()
    assert outcome().startswith("skip: TORCS's robot headers are not in")
    assert "racingline torcs setup" in outcome()
    (libdir / "torcs-bin").unlink()
    assert outcome(build=False).startswith("skip: TORCS is not installed")
    monkeypatch.setenv("CI", "true")
    assert outcome(build=False).startswith("fail: TORCS is not installed")


def test_race_table_text_and_wings_parsing():
    """The race command's table (RaceTable.text): the gap to the best robot, '-' for a driver
    without a lap; --wings-deg's forms, and its one-line error."""
    from racingline.torcs.race import RaceTable, parse_wings
    from racingline.torcs.run import RaceResult

    def result(module, best, damage=0.0):
        return RaceResult(module, "car1-trb1", "g-track-1", 3, best, None, damage, None)

    table = RaceTable("g-track-1", "car1-trb1", 3, 0.94, result("racingline", 38.5),
                      {"inferno": result("inferno", 39.25), "bt": result("bt", None, 12.0)},
                      estimate_s=36.2, wings_deg=(12.0, 8.5), profile="road")
    lines = table.text().splitlines()
    assert "(car model) at grip x0.940 (estimate 36.200 s, 0 test races)" in lines[0]
    assert "wings 12/8.5 deg" in lines[0]
    assert "speed profile road" in lines[0]
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:]}
    assert rows["racingline"][:2] == ["38.500", "-0.750"]
    assert rows["inferno"][:2] == ["39.250", "+0.000"]
    assert rows["bt"][:2] == ["-", "-"] and rows["bt"][-1] == "12"
    assert parse_wings("car") is None and parse_wings("best") == "best"
    assert parse_wings("14/9.5") == (14.0, 9.5)
    for bad in ("14", "14/x", "95/3", "nan/2", "1/2/3"):
        with pytest.raises(InputError, match="--wings-deg: expected car, best or FRONT/REAR"):
            parse_wings(bad)
