"""Minimum lap time by exact gradients of the lap-time estimate and a bounded quasi-Newton solver.

The objective is the project's lap-time estimate itself (laptime.py), as a function of the
offsets. Its gradient is computed exactly by reverse-mode differentiation of the passes
(hand-written adjoints in numba): each speed in the final profile is either clipped (by the
grip limit in the forward pass, by the forward profile in the backward pass) or propagated from
its neighbour, so the adjoint follows the branch each point took, back through the grip limits
and the friction circle to the curvatures and segment lengths, and from them to the points and
the offsets. One value-and-gradient costs about three lap-time evaluations, whatever the number
of offsets (finite differences would cost n evaluations). scipy's L-BFGS-B then minimises the lap
time inside the bounds (5.3), which it handles exactly, from the linear algorithm's
angle-minimising line. The estimate is only piecewise smooth (the branches switch), and L-BFGS-B
often ends where a switch breaks its line search; by default (`polish`) the linear algorithm's
per-vertex moves then walk on from there and L-BFGS-B runs once more. That polish costs most of
the run time (see the README; the 1 s target of issue 3 is not met yet).

Written by hand because no automatic-differentiation library differentiates a numba kernel, and
taping the passes in JAX or CasADi would be hundreds of times slower than the adjoint here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.optimize import minimize

from ..errors import InputError
from ..laptime import G, geometry, speed_profile, top_speed2


@njit(cache=True, inline="always")
def _at_and_partials(v2, ak, mu, kdf):
    """a_grip,t (2.15) and its partial derivatives by v^2 and |kappa|."""
    ag = mu * (G + kdf * v2)
    an = v2 * ak
    x = ag * ag - an * an
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    at = math.sqrt(x)
    return at, (ag * mu * kdf - an * ak) / at, -an * v2 / at


@njit(cache=True)
def flying_time_and_gradient(o, r, nrm, mu, kdf, kd, pm, p, k, d, v2, vlim2, f, gp):
    """Flying-lap time of the line with offsets o, and its gradient by o (exact, reverse mode).

    p, k, d, v2, vlim2, f, gp are scratch arrays ((n, 2) for p and gp, (n,) for the rest)."""
    n = o.shape[0]
    for i in range(n):
        p[i, 0] = r[i, 0] + o[i] * nrm[i, 0]
        p[i, 1] = r[i, 1] + o[i] * nrm[i, 1]
    geometry(p, True, k, d)
    speed_profile(k, d, mu, kdf, kd, pm, 0, v2, vlim2, f)
    vtop2 = top_speed2(kd, pm)
    start = 0
    for i in range(n):
        if vlim2[i] < vlim2[start]:
            start = i
    # time and its direct partials
    gv = np.zeros(n)
    gk = np.zeros(n)  # by |kappa|
    gd = np.zeros(n)
    total = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        si = math.sqrt(v2[i])
        sj = math.sqrt(v2[j])
        den = si + sj
        total += 2.0 * d[i] / den
        gd[i] += 2.0 / den
        c = -2.0 * d[i] / (den * den)
        gv[i] += c / (2.0 * si)
        gv[j] += c / (2.0 * sj)
    # backward pass, reversed: v_i = min(f_i, B_i(v_{i+1})), computed from start downwards
    gf = np.zeros(n)
    for s in range(1, n + 1):  # reverse order of computation: start+1, ..., start-1, start
        i = start + s
        if i >= n:
            i -= n
        j = i + 1 if i + 1 < n else 0
        if i != start and v2[i] < f[i]:  # braking: v_i = v_{i+1} + 2 d_i (a_t + k_d v_{i+1})
            w = v2[j]
            ak = abs(k[j])
            at, dat_dv, dat_dk = _at_and_partials(w, ak, mu[j], kdf)
            g = gv[i]
            gv[j] += g * (1.0 + 2.0 * d[i] * (dat_dv + kd))
            gk[j] += g * 2.0 * d[i] * dat_dk
            gd[i] += g * 2.0 * (at + kd * w)
        else:
            gf[i] += gv[i]
    # forward pass, reversed: f_j = min(vlim_j, A_{j-1}(f_{j-1})), computed from start upwards
    gvl = np.zeros(n)
    for s in range(1, n + 1):  # reverse order of computation: start-1, ..., start+1, start
        j = start - s
        if j < 0:
            j += n
        h = j - 1 if j > 0 else n - 1
        if j != start and f[j] < vlim2[j]:  # propagated from f_h
            w = f[h]
            ak = abs(k[h])
            at, dat_dv, dat_dk = _at_and_partials(w, ak, mu[h], kdf)
            drive = pm / math.sqrt(w) - kd * w
            g = gf[j]
            if drive < at:
                gf[h] += g * (1.0 + 2.0 * d[h] * (-0.5 * pm / (w * math.sqrt(w)) - kd))
                gd[h] += g * 2.0 * drive
            else:
                gf[h] += g * (1.0 + 2.0 * d[h] * dat_dv)
                gk[h] += g * 2.0 * d[h] * dat_dk
                gd[h] += g * 2.0 * at
        elif f[j] == vlim2[j] and vlim2[j] < vtop2:
            gvl[j] += gf[j]
    # v_lim^2 = mu g / (|kappa| - mu k_df)
    for i in range(n):
        if gvl[i] != 0.0:
            den = abs(k[i]) - mu[i] * kdf
            gk[i] += gvl[i] * (-mu[i] * G / (den * den))
    # geometry: kappa_i (signed) from P_h, P_i, P_j; d_i from P_i, P_j
    for i in range(n):
        gp[i, 0] = 0.0
        gp[i, 1] = 0.0
    for i in range(n):
        h = i - 1 if i > 0 else n - 1
        j = i + 1 if i + 1 < n else 0
        ux = (p[j, 0] - p[i, 0]) / d[i]
        uy = (p[j, 1] - p[i, 1]) / d[i]
        gp[j, 0] += gd[i] * ux
        gp[j, 1] += gd[i] * uy
        gp[i, 0] -= gd[i] * ux
        gp[i, 1] -= gd[i] * uy
        gks = gk[i] * (1.0 if k[i] >= 0.0 else -1.0)
        if gks == 0.0:
            continue
        ax = p[i, 0] - p[h, 0]
        ay = p[i, 1] - p[h, 1]
        bx = p[j, 0] - p[i, 0]
        by = p[j, 1] - p[i, 1]
        cx = p[j, 0] - p[h, 0]
        cy = p[j, 1] - p[h, 1]
        la = d[h]
        lb = d[i]
        lc = math.sqrt(cx * cx + cy * cy)
        prod = la * lb * lc
        if prod == 0.0:
            continue
        q = 2.0 / prod
        kk = k[i]
        # d kappa = q dX - kappa (dla/la + dlb/lb + dlc/lc), X = ax by - ay bx
        gh0 = q * (-by) - kk * (-ax / (la * la) - cx / (lc * lc))
        gh1 = q * bx - kk * (-ay / (la * la) - cy / (lc * lc))
        gi0 = q * (by + ay) - kk * (ax / (la * la) - bx / (lb * lb))
        gi1 = q * (-bx - ax) - kk * (ay / (la * la) - by / (lb * lb))
        gj0 = q * (-ay) - kk * (bx / (lb * lb) + cx / (lc * lc))
        gj1 = q * ax - kk * (by / (lb * lb) + cy / (lc * lc))
        gp[h, 0] += gks * gh0
        gp[h, 1] += gks * gh1
        gp[i, 0] += gks * gi0
        gp[i, 1] += gks * gi1
        gp[j, 0] += gks * gj0
        gp[j, 1] += gks * gj1
    grad = np.empty(n)
    for i in range(n):
        grad[i] = gp[i, 0] * nrm[i, 0] + gp[i, 1] * nrm[i, 1]
    return total, grad


def run(problem, init: np.ndarray | None = None, *, max_iter: int = 3000, memory: int = 20,
        restarts: int = 0, rel_tol: float = 1e-7, polish: bool = True,
        callback=None) -> dict:
    """L-BFGS-B on the flying-lap time from offsets `init` (default: the linear algorithm's
    angle-minimising line at a 1 cm step, a cheap start close to fast lines); with `polish`,
    then the linear algorithm on time from its line and L-BFGS-B once more. Returns offsets,
    value and counters; the result is never worse than the start."""
    if problem.objective != "time" or problem.mode != "flying":
        raise InputError("method 'mintime' minimises the flying-lap time only (for now: no "
                         "other objective, no standing start or open stage)")
    if init is None:
        from . import linear
        from .problem import LineProblem

        pre = LineProblem(problem.track, problem.vehicle, "angles", problem.mode, problem.pins)
        init = linear.run(pre, problem.track.centerline_offsets(problem.vehicle.width_m),
                          min_step_m=0.01)["offsets"]
    lo, hi = problem.bounds
    r = problem.track.xy
    nrm = np.ascontiguousarray(problem.track.normals)
    _obj, _closed, mu, kdf, kd, pm, _mode = problem.kernel_args
    n = problem.n
    p, gp = np.empty((n, 2)), np.empty((n, 2))
    k, d, v2, vlim2, f = (np.empty(n) for _ in range(5))
    count = [0]

    def fun(x: np.ndarray) -> tuple[float, np.ndarray]:
        count[0] += 1
        return flying_time_and_gradient(np.ascontiguousarray(x), r, nrm, mu, kdf, kd, pm, p, k,
                                        d, v2, vlim2, f, gp)

    x0 = problem.clip(init)
    bounds = list(zip(lo, hi, strict=True))
    x = x0
    best = problem.evaluate(x0)
    nit = 0
    message = ""
    for _ in range(restarts + 1):
        # the piecewise-smooth estimate ends line searches early; a fresh start (new memory)
        # from the best point goes on while that still gains
        res = minimize(fun, x, jac=True, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": max_iter, "maxcor": memory, "ftol": 1e-15,
                                "gtol": 1e-10, "maxfun": 4 * max_iter})
        nit += int(res.nit)
        message = str(res.message)
        xr = problem.clip(res.x)
        value = problem.evaluate(xr)
        gain = best - value
        if value < best:
            x, best = xr, value
        if callback is not None:
            callback({"value": best, "iterations": nit})
        if gain <= rel_tol * best:
            break
    evaluations = count[0]
    if polish:
        # L-BFGS-B stops where a branch switch breaks its line search; the linear algorithm's
        # per-vertex moves walk on from there, then the quasi-Newton search once more
        from . import linear

        lin = linear.run(problem, x, levels=0, step_m=0.1, min_step_m=0.001)
        again = run(problem, lin["offsets"], max_iter=max_iter, memory=memory,
                    restarts=restarts, rel_tol=rel_tol, polish=False)
        evaluations += lin["evaluations"] + again["evaluations"]
        nit += again["iterations"]
        for cand in (lin, again):
            if cand["value"] < best:
                x, best = cand["offsets"], cand["value"]
    return {"offsets": x, "value": best, "evaluations": evaluations, "iterations": nit,
            "message": message}
