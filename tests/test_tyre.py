"""The Magic Formula's inverse and a tyre's cornering drag (racingline.tyre)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from racingline.tyre import side_force_share, slip_angle, slip_drag


@pytest.mark.parametrize("b, c, e", [(20.0, 1.4, 0.0), (14.0, 1.6, -0.5), (30.0, 1.3, 0.6)])
def test_slip_angle_inverts_the_magic_formula(b, c, e):
    peak = math.tan(0.5 * math.pi / c)  # x at the peak for E = 0; with E, solve for it
    alpha_peak = slip_angle(1.0, b, c, e)
    assert side_force_share(alpha_peak, b, c, e) == pytest.approx(1.0, abs=1e-12)
    if e == 0.0:
        assert alpha_peak == pytest.approx(peak / b, rel=1e-12)
    for alpha in np.linspace(0.0, 0.98 * alpha_peak, 9):
        u = side_force_share(alpha, b, c, e)
        assert slip_angle(u, b, c, e) == pytest.approx(alpha, abs=1e-12)
    assert slip_angle(1.5, b, c, e) == alpha_peak  # past the peak: the peak's slip


def test_drag_is_the_linear_range_law_for_small_forces_and_grows_faster_near_the_peak():
    b, c, fmax = 20.0, 1.4, 4000.0
    for fy in (10.0, 40.0):  # small share of the peak: a = fy / (B C D), drag = fy a
        assert slip_drag(fy, fmax, b, c, 0.0) == pytest.approx(fy * fy / (b * c * fmax),
                                                               rel=1e-3)
        assert slip_drag(-fy, fmax, b, c, 0.0) == slip_drag(fy, fmax, b, c, 0.0)
    # at 97 % of the peak the slip is twice the linear range's (B a = tan(asin(0.97) / 1.4)
    # = 1.40 against 0.97 / 1.4 = 0.69), and so is the drag
    fy = 0.97 * fmax
    ratio = slip_drag(fy, fmax, b, c, 0.0) / (fy * fy / (b * c * fmax))
    assert 1.9 < ratio < 2.1
    assert slip_drag(fy, 0.0, b, c, 0.0) == 0.0 and slip_drag(0.0, fmax, b, c, 0.0) == 0.0
