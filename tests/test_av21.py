"""The av21 preset (the Dallara AV21 of TUM's 3-D racing-line planning): every figure its TOML
traces to params_dallaraAV21.yml is that file's, or its arithmetic."""

from __future__ import annotations

import math
import re

import pytest

from racingline import Vehicle
from racingline.circuits import TUM_3D
from racingline.vehicle import G

YML = TUM_3D / "params_dallaraAV21.yml"  # bundled with the 3-D tracks
#: the file's figures (copied, so that the arithmetic below reads as the file's; the test
#: below checks the copy against the file)
FILE = {"m": 750.0, "C_D_A": 0.725, "C_Lf_A": 0.522, "C_Lr_A": 1.034, "h": 0.275, "w": 2.971,
        "a": 1.724, "b": 1.247, "T": 1.5815, "epsilon": 0.5, "gamma": 1.0, "P_max": 357000.0,
        "delta_max": 0.43, "total_width": 1.93, "p_Cy_1": 1.603, "p_Dy_1": 1.654,
        "p_Dy_2": -0.1783, "p_Ey_1": -1.409, "p_Ky_1": -53.05, "p_Ky_2": 4.1265,
        "lambda_mu_y": 0.84, "N_0": 3114.0, "p_Dx_1": 1.7168, "p_Dx_2": -0.289,
        "lambda_mu_x": 0.93, "rho": 1.225, "v_max": 90.0}


def test_the_copy_is_the_files():
    got = {}
    for line in YML.read_text().splitlines():
        m = re.match(r"\s+(\w+):\s*([-0-9.eE+]+)", line)
        if m:
            got[m.group(1)] = float(m.group(2))
    for key, value in FILE.items():
        assert got[key] == value, key


def test_the_preset_is_the_files_figures():
    f = FILE
    car = Vehicle.preset("av21")
    d = car.dynamics
    assert car.mass_kg == f["m"] and car.width_m == f["total_width"]
    assert car.power_kw * 1000.0 == f["P_max"]
    assert car.frontal_area_m2 * car.drag_coefficient == pytest.approx(f["C_D_A"])
    assert car.frontal_area_m2 * car.downforce_coefficient == pytest.approx(
        f["C_Lf_A"] + f["C_Lr_A"])
    assert d.wheelbase_m == f["w"] == pytest.approx(f["a"] + f["b"])
    assert d.cg_height_m == f["h"] and d.track_width_m == f["T"]
    assert d.front_weight_fraction == pytest.approx(f["b"] / f["w"], abs=1e-4)
    assert d.aero_front_fraction == pytest.approx(f["C_Lf_A"] / (f["C_Lf_A"] + f["C_Lr_A"]),
                                                  abs=1e-4)
    assert d.roll_stiffness_front_fraction == f["epsilon"]
    assert d.brake_front_fraction == pytest.approx(f["gamma"] / (1.0 + f["gamma"]))
    assert d.steer_max_rad == f["delta_max"] and d.transmission == "cvt"
    # the tyre at the static wheel load
    fz = f["m"] * G / 4.0
    dfz = (fz - f["N_0"]) / f["N_0"]
    mu_y = f["p_Dy_1"] * (1.0 + f["p_Dy_2"] * dfz) * f["lambda_mu_y"]
    mu_x = f["p_Dx_1"] * (1.0 + f["p_Dx_2"] * dfz) * f["lambda_mu_x"]
    assert car.mu == pytest.approx(mu_y, abs=5e-4)
    k_y = abs(f["p_Ky_1"]) * f["N_0"] * math.sin(2.0 * math.atan(fz / (f["p_Ky_2"] * f["N_0"])))
    assert d.tyre_b == pytest.approx(k_y / (f["p_Cy_1"] * mu_y * fz), abs=0.01)
    assert d.tyre_b_rear == d.tyre_b
    assert d.tyre_c == f["p_Cy_1"] and d.tyre_e == f["p_Ey_1"]
    # K_y's growth with the load there: F_z^(1 - q)
    x = fz / (f["p_Ky_2"] * f["N_0"])
    slope = x * 2.0 / (1.0 + x * x) / math.tan(2.0 * math.atan(x))
    assert 1.0 - d.tyre_load_sensitivity == pytest.approx(slope, abs=0.005)
    # the brakes lock the tyres at v_max
    downforce = 0.5 * f["rho"] * (f["C_Lf_A"] + f["C_Lr_A"]) * f["v_max"] ** 2
    assert d.brake_force_n >= mu_x * (f["m"] * G + downforce)
