"""The lap-time estimate and its exact gradient by the offsets, for every lap mode, optionally
smoothed (the objective of `mintime`).

One kernel, `time_and_gradient`, runs the passes of `racingline.laptime` on the line with
offsets o (P_i = R_i + o_i n_i, 5.2) and differentiates the time in reverse mode: it records
each step of the forward and backward passes (the node speeds and which branch each min took)
and walks them back, through the friction circle (2.15), the grip limit (3.2) and the geometry
(5.7) to the points and the offsets. One value-and-gradient costs a few lap-time evaluations,
whatever the number of offsets.

The estimate is only piecewise smooth: each pass takes a min (limit or propagated speed, drive
or grip), so the lap time is locally the largest of smooth branches, and a gradient method
stalls where branches cross, which is exactly where fast lines lie (an apex whose curvature is
spread over several vertices). With `eps > 0` the kernel returns a smoothed estimate instead,
for continuation: every min(a, b) of speeds^2 in the passes becomes the soft minimum
m - tau log(1 + exp(-|a - b| / tau)) with tau = eps * 2 d_ref mu g (a fraction eps of the
speed^2 a segment of the centre line gains at full grip; d_ref is fixed, so tau does not move
with the line), min(drive, grip) of accelerations the same with tau = eps * mu g, and the
friction circle's sqrt(x) becomes sqrt(x + delta^2) - delta with delta = 0.1 eps mu g. In a
flying lap both passes run two laps from the slowest vertex (the backward one capped by the
forward one's second lap) and the time is taken where both have settled, so the smoothed
value does not depend on which vertex is the slowest. As eps shrinks it tends to the estimate;
`eps = 0` is the estimate itself, equal to `laptime.lap_time_kernel` to rounding.

Modes as in `laptime`: the passes run over nodes 0..N along the line. Flying (N = 2n): node q
is vertex (s + q) mod n from the slowest vertex s, whose speed (its limit, or the top speed)
starts the first lap; standing (N = n): node 0 is vertex 0 at rest and node n is vertex 0
again at the end speed; open (N = n - 1): from rest at the first vertex to the last.

Written by hand because no automatic-differentiation library differentiates a numba kernel, and
taping the passes in JAX or CasADi would be hundreds of times slower than this adjoint.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernels import (
    arrive_state,
    corner_limit3,
    geometry,
    model_top_speed2,
    put_state,
    same_state,
    start_state,
)
from ..kernels.envelope import (
    E_A2,
    E_B2,
    E_KDF,
    E_MU,
    car_corner_limit2,
    car_corner_limit3,
    car_tyre,
    car_tyre3,
    engine,
    gearbox_step,
    shift_charge,
    shift_loss,
)
from ..kernels.road import RD_C, RD_E, RD_GN, RD_GT, RD_GY, RD_KV, RD_S, RD_SEC
from ..vehicle import G


@njit(cache=True, inline="always")
def _smin(a, b, tau):
    """Soft minimum m - tau log(1 + exp(-|a - b| / tau)) of a, b (either may be inf) and its
    partials; the exact min where tau = 0 or |a - b| > 25 tau (then it differs by < 1e-11 tau)."""
    if a <= b:
        if tau == 0.0 or b - a > 25.0 * tau:
            return a, 1.0, 0.0
        e = math.exp((a - b) / tau)
        return a - tau * math.log1p(e), 1.0 / (1.0 + e), e / (1.0 + e)
    if tau == 0.0 or a - b > 25.0 * tau:
        return b, 0.0, 1.0
    e = math.exp((b - a) / tau)
    return b - tau * math.log1p(e), e / (1.0 + e), 1.0 / (1.0 + e)


@njit(cache=True, inline="always")
def _grip_t(w, kap, mu, kdf, delta):
    """a_grip,t (2.15) at speed^2 w and signed curvature kap, smoothed by delta; partials by w
    and kap."""
    ag = mu * (G + kdf * w)
    x = ag * ag - (w * kap) ** 2
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    root = math.sqrt(x + delta * delta)
    c = 0.5 / root
    return root - delta, c * (2.0 * ag * mu * kdf - 2.0 * w * kap * kap), c * (-2.0 * w * w * kap)


@njit(cache=True, inline="always")
def _grip_t3(w, kap, mu, road, i, kdf, delta):
    """a_grip,t (2.15) on a 3-D road (`kernels.road`, vertex i) at speed^2 w and signed
    ground curvature kap: sqrt((mu N)^2 - F_y^2), N = GN + (k_df + KV - kap S) w and F_y =
    w (kap C + E) + GY, smoothed by delta; partials by w and kap."""
    kn = kdf + road[RD_KV, i] - kap * road[RD_S, i]
    ag = mu * (road[RD_GN, i] + kn * w)
    a = kap * road[RD_C, i] + road[RD_E, i]
    ay = w * a + road[RD_GY, i]
    x = ag * ag - ay * ay
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    root = math.sqrt(x + delta * delta)
    c = 1.0 / root
    return (root - delta, c * (ag * mu * kn - ay * a),
            c * (-ag * mu * road[RD_S, i] * w - ay * road[RD_C, i] * w))


@njit(cache=True)
def _car_tyre3(w, kap, s, road, i, kdf, env, base, delta):
    """The car's tyre force of table `base` on a 3-D road (`kernels.envelope.car_tyre3`) at
    speed^2 w and signed ground curvature kap, with its partials by w and kap through the
    lateral force and the load."""
    kn = kdf + road[RD_KV, i] - kap * road[RD_S, i]
    a = kap * road[RD_C, i] + road[RD_E, i]
    ay = w * a + road[RD_GY, i]
    t, tw, ty, tl = car_tyre3(w, ay, s, road[RD_GN, i], kn, env, base, delta)
    return (t, tw + ty * a + tl * (kn - env[E_KDF]),
            ty * road[RD_C, i] * w - tl * road[RD_S, i] * w)


@njit(cache=True)
def _limit3_slope(kap, mu, kdf, road, i, u):
    """d u / d kappa of the point mass's cornering limit on a 3-D road, u = r / c at its
    active bound (`kernels.corner_limit3`: c = +-(kappa C + E) - mu (k_n - kappa S)): -u/c
    dc/dkappa; 0 where no bound or the limit is 0."""
    if math.isinf(u) or u <= 0.0:
        return 0.0
    a = kap * road[RD_C, i] + road[RD_E, i]
    kn = kdf + road[RD_KV, i] - kap * road[RD_S, i]
    best = 0.0
    slope = 0.0
    for sg in (1.0, -1.0):
        c = sg * a - mu * kn
        if c > 1e-12:
            x = (mu * road[RD_GN, i] - sg * road[RD_GY, i]) / c
            if slope == 0.0 or x < best:
                best = x
                slope = -x / c * (sg * road[RD_C, i] + mu * road[RD_S, i])
    return slope


#: the rows of `time_and_gradient`'s parameter adjoints (gpar): d T / d mu_i and the shares
#: of d T / d k_df, d T / d k_d and d T / d (P/m) of the passes' steps at vertex i
PARAMETERS = ("mu", "k_downforce", "k_drag", "power_per_mass")


@njit(cache=True, inline="always")
def _grip_t_par(w, ay, mu, gn, kn, delta):
    """Partials of a_grip,t = sqrt((mu (gn + kn w))^2 - ay^2) (2.15) by mu and by k_df (kn's
    share of it) at speed^2 w and lateral force ay, smoothed by delta as `_grip_t`."""
    ag = mu * (gn + kn * w)
    x = ag * ag - ay * ay
    if x <= 0.0:
        return 0.0, 0.0
    root = math.sqrt(x + delta * delta)
    return ag * (gn + kn * w) / root, ag * mu * w / root


@njit(cache=True, inline="always")
def _grip_par(w, kap, mu, kdf, road, i, delta):
    """`_grip_t_par` at speed^2 w and signed curvature kap of vertex i, on a flat road (road
    empty: the load g + k_df w, the lateral force w kap) or a 3-D one (`_grip_t3`'s)."""
    if road.shape[0] == 0:
        return _grip_t_par(w, w * kap, mu, G, kdf, delta)
    kn = kdf + road[RD_KV, i] - kap * road[RD_S, i]
    ay = w * (kap * road[RD_C, i] + road[RD_E, i]) + road[RD_GY, i]
    return _grip_t_par(w, ay, mu, road[RD_GN, i], kn, delta)


@njit(cache=True)
def _limit_par(kap, mu, kdf, road, i, u):
    """Partials of the point mass's cornering limit u = v_lim^2 by mu and k_df: on a flat road
    u = mu g / (|kappa| - mu k_df) (3.2), on a 3-D one u = r / c at `corner_limit3`'s active
    bound (r = mu GN - sg GY, c = sg (kappa C + E) - mu k_n); 0 where u is inf or 0."""
    if math.isinf(u) or u <= 0.0:
        return 0.0, 0.0
    if road.shape[0] == 0:
        return u / mu + u * u * kdf / (mu * G), u * u / G
    a = kap * road[RD_C, i] + road[RD_E, i]
    kn = kdf + road[RD_KV, i] - kap * road[RD_S, i]
    best = np.inf
    dmu = 0.0
    dkdf = 0.0
    for sg in (1.0, -1.0):
        c = sg * a - mu * kn
        if c > 1e-12:
            r = mu * road[RD_GN, i] - sg * road[RD_GY, i]
            x = r / c if r > 0.0 else 0.0
            if x < best:
                best = x
                if r > 0.0:
                    dmu, dkdf = (road[RD_GN, i] + x * kn) / c, x * mu / c
                else:
                    dmu, dkdf = 0.0, 0.0
    return dmu, dkdf


@njit(cache=True)
def time_and_gradient(o, r, nrm, dref, mu, kdf, kd, pm, mode, env, road, eps, p, gp, k, d, u,
                      vx, f, v, tape, ix, gst, grad, gpar):
    """Lap time (mode 0 flying, 1 standing, 2 open) of the line with offsets o and its gradient
    (written into grad), under the point mass (env empty) or the car's envelope env (the
    tables' interpolation differentiated as it is: piecewise linear), on a flat road or a 3-D
    one (`road`, `kernels.road`: its terms are the vertices', constant in the offsets, and
    d the path's lengths, SEC times the ground's); smoothed for eps > 0
    (see the module), the soft minima's widths scaled by the fixed segment lengths dref (the
    centre line's). Scratch: p, gp (n, 2); k, d, u (n,: v_lim^2); vx (int, 2n + 1); f, v
    (2n + 1,); tape (10, 2n + 1); ix (int, 2, 2n + 1); gst (4, 2n + 1: the gearbox's state
    at each node, `kernels.put_state`).

    gpar: (4, n) to have the same reverse sweep also give the time's derivatives by the
    vehicle's four numbers (`PARAMETERS`), per vertex: row 0 d T / d mu_i, rows 1-3 the shares
    of d T / d k_df, d T / d k_d and d T / d (P/m) of the steps taken at vertex i (the forward
    step leaving it, the backward step reaching it, its cornering limit; the flying lap's
    drag-limited start at the slowest vertex): each row's sum is the derivative. The passes
    record these partials on a tape of their own only then; (0, n) or (0, 0): none, nothing
    recorded. The point mass only (the car's envelope: NaN); with eps > 0 the soft minima's
    widths are held fixed (their own dependence on mu is left out)."""
    n = o.shape[0]
    car = env.shape[0] > 0
    want = gpar.shape[0] > 0 and not car  # the parameters' adjoints
    if want:
        gpar[:, :] = 0.0
    mu_ref = env[E_MU] if car else 1.0
    a2 = int(env[E_A2]) if car else 0
    b2 = int(env[E_B2]) if car else 0
    du = np.zeros(n)  # the car's d v_lim^2 / d|kappa|
    for i in range(n):
        p[i, 0] = r[i, 0] + o[i] * nrm[i, 0]
        p[i, 1] = r[i, 1] + o[i] * nrm[i, 1]
    geometry(p, mode != 2, k, d)
    road3 = road.shape[0] > 0
    dg = d.copy() if road3 else d  # the ground's segments (the geometry's adjoint)
    if road3:
        for i in range(n):
            d[i] *= road[RD_SEC, i]
    # u = v_lim^2 = mu g / (|kappa| - mu k_df) (3.2), inf where there is no limit; on a 3-D
    # road du is d u / d kappa (signed), else d u / d|kappa| for the car
    start = 0
    for i in range(n):
        if road3:
            if car:
                u[i], du[i] = car_corner_limit3(k[i], mu[i] / mu_ref, road[RD_GN, i],
                                                kdf + road[RD_KV, i], env, road, i)
            else:
                u[i] = corner_limit3(k[i], mu[i], road[RD_GN, i], kdf + road[RD_KV, i],
                                     road, i)
                du[i] = _limit3_slope(k[i], mu[i], kdf, road, i, u[i])
        elif car:
            u[i], du[i] = car_corner_limit2(k[i], mu[i] / mu_ref, G, kdf, env)
        else:
            den = abs(k[i]) - mu[i] * kdf
            u[i] = mu[i] * G / den if den > 1e-12 else np.inf
        if u[i] < u[start]:
            start = i
    vtop2 = model_top_speed2(kd, pm, env)
    if mode == 0:
        # two laps from the slowest vertex; the second is the periodic profile, whatever the
        # start (the smoothed passes then do not depend on which vertex is the slowest)
        nf = 2 * n
        for q in range(nf + 1):
            i = start + q
            while i >= n:
                i -= n
            vx[q] = i
        w0, dw0_a, dw0_b = _smin(u[start], vtop2, eps * 2.0 * dref[start] * mu[start] * G)
        f[0] = w0
        nt = n  # the nodes 0..n of the time sum
        bstop = 0  # the backward pass fills nodes 2n - 1 .. 0, capped by the second lap
        off = n
    else:
        nf = n if mode == 1 else n - 1
        for q in range(nf + 1):
            vx[q] = q if q < n else 0
        dw0_a = 0.0
        dw0_b = 0.0
        f[0] = 0.0
        nt = nf
        bstop = 1  # node 0 stays at rest
        off = 0
    # the parameters' tape: per forward step the partials of f_{q+1} by mu_h, k_df, k_d, P/m
    # (rows 0-3), per backward step those of v_q by mu_j, k_df, k_d (4-6)
    ptape = np.zeros((7, nf + 1 if want else 0))
    # forward pass over segments q: node q -> q + 1; the tape keeps, per step, the partials
    # of f_{q+1} by v_lim,j^2 (0), by f_q (1), by kappa_h (2) and by d_h (3)
    # flying: once lap 2 reaches a node bit-equal to lap 1's (and in the same gearbox state),
    # every later step repeats lap 1's exactly (the same vertex, speed and cap), so they are
    # copied, not recomputed. The car's gearbox (kernels.envelope.gearbox_step) sets the share
    # c = c0 r of its shift band's cost a step pays: r from f_q against the highest speed^2
    # since the up-shift (node ix[0, q]: tape row 8 keeps f_{q+1}'s partial by it), c0 from
    # the descent's lowest (node ix[1, q], row 9)
    gbx, c0, wmax, wlow = arrive_state(env, f[0]) if mode == 0 else start_state(env, f[0])
    put_state(gst, 0, gbx, c0, wmax, wlow)
    m_max = 0  # the nodes the state's wmax and wlow are, and the one c0 was taken from
    m_low = 0
    m_c0 = 0
    dc0 = 0.0  # dc0 / d f[m_c0]
    for q in range(nf):
        h = vx[q]
        j = vx[q + 1]
        w = f[q]
        tau = eps * 2.0 * dref[h] * mu[h] * G
        # a_a >= -k_d v^2 - log(2) eps mu g for both models (drive and grip >= 0, their soft
        # minimum at most tau log 2 below): where even that leaves the speed above the next
        # limit by more than the soft minimum's reach, the step is the limit exactly (its
        # partials 1 by it, 0 else) and the drive and grip need no lookup
        climb = 2.0 * d[h] * road[RD_GT, h] if road3 and road[RD_GT, h] > 0.0 else 0.0
        if u[j] > 1e-9 and w * (1.0 - 2.0 * d[h] * kd) - climb - u[j] > (
                25.0 * tau + 2.0 * d[h] * eps * mu[h] * G + 1e-12 * w):
            f[q + 1] = u[j]
            tape[0, q] = 1.0
            tape[1, q] = 0.0
            tape[2, q] = 0.0
            tape[3, q] = 0.0
            tape[8, q] = 0.0
            tape[9, q] = 0.0
        else:
            dmax = 0.0  # d a_a / d wmax, d a_a / d wlow (through the shift charge)
            dlow = 0.0
            pkd = 0.0  # d a_a / d k_d, d a_a / d (P/m) (the point mass's drive)
            ppm = 0.0
            if car:  # min(engine, tyres) - drag
                if road3:
                    at, dat_w, dat_k = _car_tyre3(w, k[h], mu[h] / mu_ref, road, h, kdf, env,
                                                  a2, 0.1 * eps * mu[h] * G)
                else:
                    at, dat_w, dat_k = car_tyre(w, k[h], mu[h] / mu_ref, G, kdf, env, a2,
                                                0.1 * eps * mu[h] * G)
                fe, dfe = engine(env, w)
                fx, sd, st = _smin(fe, at, eps * mu[h] * G)
                dfx_w = sd * dfe + st * dat_w
                c, rr, dr_w, dr_m = shift_charge(env, c0, wmax, w)
                aa, hq, hf, hw, hc = shift_loss(env, w, fx - kd * w, fx, c)
                daa_w = hq * (dfx_w - kd) + hf * dfx_w + hw + hc * c0 * dr_w
                dmax = hc * c0 * dr_m
                dlow = hc * dc0 * rr
                kfac = (hq + hf) * st
            else:
                if road3:
                    at, dat_w, dat_k = _grip_t3(w, k[h], mu[h], road, h, kdf,
                                                0.1 * eps * mu[h] * G)
                else:
                    at, dat_w, dat_k = _grip_t(w, k[h], mu[h], kdf, 0.1 * eps * mu[h] * G)
                if w > 0.0:
                    drive = pm / math.sqrt(w) - kd * w
                    aa, sd, st = _smin(drive, at, eps * mu[h] * G)
                    daa_w = sd * (-0.5 * pm / (w * math.sqrt(w)) - kd) + st * dat_w
                    if want:
                        pkd, ppm = -sd * w, sd / math.sqrt(w)
                else:
                    aa, st, daa_w = at, 1.0, dat_w
                kfac = st
            if road3:  # gravity along the path
                aa -= road[RD_GT, h]
            prop = w + 2.0 * d[h] * aa
            if prop < 1e-9:  # (never on a drivable line) a stop: no dependence on f_q
                prop, kfac, daa_w, aa, dmax, dlow = 1e-9, 0.0, -0.5 / d[h], 0.0, 0.0, 0.0
                pkd, ppm = 0.0, 0.0
            s, sl, sp = _smin(u[j], prop, tau)
            f[q + 1] = s
            tape[0, q] = sl
            tape[1, q] = sp * (1.0 + 2.0 * d[h] * daa_w)
            tape[2, q] = sp * 2.0 * d[h] * kfac * dat_k
            tape[3, q] = sp * 2.0 * aa
            tape[8, q] = sp * 2.0 * d[h] * dmax
            tape[9, q] = sp * 2.0 * d[h] * dlow
            if want:
                gmu, gkdf = _grip_par(w, k[h], mu[h], kdf, road, h, 0.1 * eps * mu[h] * G)
                c2 = sp * 2.0 * d[h]
                ptape[0, q] = c2 * kfac * gmu
                ptape[1, q] = c2 * kfac * gkdf
                ptape[2, q] = c2 * pkd
                ptape[3, q] = c2 * ppm
        ix[0, q] = m_max
        ix[1, q] = m_c0
        if car:
            old_max, old_low = wmax, wlow
            gbx, c0, wmax, wlow, up, dlo = gearbox_step(env, gbx, c0, wmax, wlow, f[q + 1])
            if up:
                m_c0, dc0, m_max = m_low, dlo, q + 1
            else:
                if wmax != old_max:
                    m_max = q + 1
                if wlow != old_low:
                    m_low = q + 1
            put_state(gst, q + 1, gbx, c0, wmax, wlow)
        if mode == 0 and q + 1 >= n and f[q + 1] == f[q + 1 - n] and (
                not car or same_state(gst, q + 1 - n, gbx, c0, wmax, wlow)):
            for r in range(q + 1, nf):
                f[r + 1] = f[r + 1 - n]
                for row in (0, 1, 2, 3, 8, 9):
                    tape[row, r] = tape[row, r - n]
                if want:
                    for row in range(4):
                        ptape[row, r] = ptape[row, r - n]
                ix[0, r] = ix[0, r - n] + n
                ix[1, r] = ix[1, r - n] + n
            break
    # backward pass from the last node: v_q = smin(cap_q, v_{q+1} + 2 d (a_grip,t + k_d v^2)),
    # cap_q = f of node q (of the second lap when flying); the tape keeps the partials of v_q
    # by its cap (4), v_{q+1} (5), kappa_j (6), d_h (7)
    v[nf] = f[nf]
    for q in range(nf - 1, bstop - 1, -1):
        h = vx[q]
        j = vx[q + 1]
        w = v[q + 1]
        c = q if mode != 0 else (q + off if q < n else q)
        tau = eps * 2.0 * dref[h] * mu[j] * G
        # braking only adds speed going backwards: a cap below w by more than the soft
        # minimum's reach is the step exactly, with no lookup of the grip
        if w - f[c] > 25.0 * tau or (tau == 0.0 and f[c] <= w):
            v[q] = f[c]
            tape[4, q] = 1.0
            tape[5, q] = 0.0
            tape[6, q] = 0.0
            tape[7, q] = 0.0
        else:
            if road3:
                if car:
                    at, dat_w, dat_k = _car_tyre3(w, k[j], mu[j] / mu_ref, road, j, kdf, env,
                                                  b2, 0.1 * eps * mu[j] * G)
                else:
                    at, dat_w, dat_k = _grip_t3(w, k[j], mu[j], road, j, kdf,
                                                0.1 * eps * mu[j] * G)
                at += road[RD_GT, j]  # a climb helps the brakes (no partial: a constant)
            elif car:  # the tyres' and brakes' force
                at, dat_w, dat_k = car_tyre(w, k[j], mu[j] / mu_ref, G, kdf, env, b2,
                                            0.1 * eps * mu[j] * G)
            else:
                at, dat_w, dat_k = _grip_t(w, k[j], mu[j], kdf, 0.1 * eps * mu[j] * G)
            prop = w + 2.0 * d[h] * (at + kd * w)
            s, sa, sb = _smin(f[c], prop, tau)
            v[q] = s
            tape[4, q] = sa
            tape[5, q] = sb * (1.0 + 2.0 * d[h] * (dat_w + kd))
            tape[6, q] = sb * 2.0 * d[h] * dat_k
            tape[7, q] = sb * 2.0 * (at + kd * w)
            if want:
                gmu, gkdf = _grip_par(w, k[j], mu[j], kdf, road, j, 0.1 * eps * mu[j] * G)
                c2 = sb * 2.0 * d[h]
                ptape[4, q] = c2 * gmu
                ptape[5, q] = c2 * gkdf
                ptape[6, q] = c2 * w
        # flying: lap 2 bit-equal to lap 1 at this node repeats it from here (as forward)
        if mode == 0 and q <= n and v[q] == v[q + n]:
            for r in range(q - 1, bstop - 1, -1):
                v[r] = v[r + n]
                for row in range(4, 8):
                    tape[row, r] = tape[row, r + n]
                if want:
                    for row in range(4, 7):
                        ptape[row, r] = ptape[row, r + n]
            break
    if mode != 0:
        v[0] = f[0]
    # time (5.5, 5.6) over nodes 0..nt and its partials by their speeds^2 and by d
    total = 0.0
    gv = np.zeros(nf + 1)
    gd = np.zeros(n)
    gk = np.zeros(n)
    gu = np.zeros(n)
    for q in range(nt):
        h = vx[q]
        si = math.sqrt(v[q])
        sj = math.sqrt(v[q + 1])
        den = si + sj
        total += 2.0 * d[h] / den
        gd[h] += 2.0 / den
        c = -2.0 * d[h] / (den * den)
        if si > 0.0:
            gv[q] += c / (2.0 * si)
        if sj > 0.0:
            gv[q + 1] += c / (2.0 * sj)
    # backward pass, reversed (q = bstop .. nf - 1)
    gf = np.zeros(nf + 1)
    for q in range(bstop, nf):
        g = gv[q]
        if g == 0.0:
            continue
        c = q if mode != 0 else (q + off if q < n else q)
        gf[c] += g * tape[4, q]
        gv[q + 1] += g * tape[5, q]
        gk[vx[q + 1]] += g * tape[6, q]
        gd[vx[q]] += g * tape[7, q]
        if want:
            for row in range(3):
                gpar[row, vx[q + 1]] += g * ptape[4 + row, q]
    gf[nf] += gv[nf]
    if mode != 0:
        gf[0] += gv[0]
    # forward pass, reversed (q = nf - 1 .. 0)
    for q in range(nf - 1, -1, -1):
        g = gf[q + 1]
        if g == 0.0:
            continue
        gu[vx[q + 1]] += g * tape[0, q]
        gf[q] += g * tape[1, q]
        gk[vx[q]] += g * tape[2, q]
        gd[vx[q]] += g * tape[3, q]
        if tape[8, q] != 0.0:
            gf[ix[0, q]] += g * tape[8, q]
        if tape[9, q] != 0.0:
            gf[ix[1, q]] += g * tape[9, q]
        if want:
            for row in range(4):
                gpar[row, vx[q]] += g * ptape[row, q]
    if mode == 0 and gf[0] != 0.0 and dw0_a != 0.0:
        gu[start] += gf[0] * dw0_a
    if want and mode == 0 and gf[0] != 0.0 and dw0_b != 0.0 and kd > 0.0:
        # the start at the drag-limited top speed^2 (P / (m k_d))^(2/3)
        gpar[2, start] -= gf[0] * dw0_b * 2.0 * vtop2 / (3.0 * kd)
        gpar[3, start] += gf[0] * dw0_b * 2.0 * vtop2 / (3.0 * pm)
    # v_lim^2 by |kappa|: -v_lim^4 / (mu g) (the car's: its own), with the sign of kappa
    for i in range(n):
        if gu[i] != 0.0 and not math.isinf(u[i]):
            if want:
                dmu, dkdf = _limit_par(k[i], mu[i], kdf, road, i, u[i])
                gpar[0, i] += gu[i] * dmu
                gpar[1, i] += gu[i] * dkdf
            if road3:
                gk[i] += gu[i] * du[i]
                continue
            dk = du[i] if car else -u[i] * u[i] / (mu[i] * G)
            gk[i] += gu[i] * dk * (1.0 if k[i] >= 0.0 else -1.0)
    # a 3-D road's path lengths are SEC times the ground's
    if road3:
        for i in range(n):
            gd[i] *= road[RD_SEC, i]
    # geometry: kappa_i (signed) from P_h, P_i, P_j; d_i from P_i, P_j
    for i in range(n):
        gp[i, 0] = 0.0
        gp[i, 1] = 0.0
    closed = mode != 2
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        if closed or i + 1 < n:
            ux = (p[j, 0] - p[i, 0]) / dg[i]
            uy = (p[j, 1] - p[i, 1]) / dg[i]
            gp[j, 0] += gd[i] * ux
            gp[j, 1] += gd[i] * uy
            gp[i, 0] -= gd[i] * ux
            gp[i, 1] -= gd[i] * uy
        gks = gk[i]
        if gks == 0.0 or (not closed and (i == 0 or i == n - 1)):
            continue
        h = i - 1 if i > 0 else n - 1
        ax = p[i, 0] - p[h, 0]
        ay = p[i, 1] - p[h, 1]
        bx = p[j, 0] - p[i, 0]
        by = p[j, 1] - p[i, 1]
        cx = p[j, 0] - p[h, 0]
        cy = p[j, 1] - p[h, 1]
        la = dg[h]
        lb = dg[i]
        lc = math.sqrt(cx * cx + cy * cy)
        prod = la * lb * lc
        if prod == 0.0:
            continue
        qq = 2.0 / prod
        kk = k[i]
        # d kappa = q dX - kappa (dla/la + dlb/lb + dlc/lc), X = ax by - ay bx
        gp[h, 0] += gks * (qq * (-by) - kk * (-ax / (la * la) - cx / (lc * lc)))
        gp[h, 1] += gks * (qq * bx - kk * (-ay / (la * la) - cy / (lc * lc)))
        gp[i, 0] += gks * (qq * (by + ay) - kk * (ax / (la * la) - bx / (lb * lb)))
        gp[i, 1] += gks * (qq * (-bx - ax) - kk * (ay / (la * la) - by / (lb * lb)))
        gp[j, 0] += gks * (qq * (-ay) - kk * (bx / (lb * lb) + cx / (lc * lc)))
        gp[j, 1] += gks * (qq * ax - kk * (by / (lb * lb) + cy / (lc * lc)))
    for i in range(n):
        grad[i] = gp[i, 0] * nrm[i, 0] + gp[i, 1] * nrm[i, 1]
    if car and gpar.shape[0] > 0:
        gpar[:, :] = np.nan  # the car's envelope: not differentiated by its parameters
    return total


class TimeGradient:
    """Value-and-gradient of the (smoothed) lap time of a LineProblem, with its scratch
    arrays."""

    def __init__(self, problem) -> None:
        _obj, _closed, mu, kdf, kd, pm, mode, env, road = problem.kernel_args
        n = problem.n
        xy = np.ascontiguousarray(problem.track.xy, dtype=np.float64)
        dref = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
        self.args = (xy, np.ascontiguousarray(problem.track.normals, dtype=np.float64), dref,
                     np.ascontiguousarray(mu, dtype=np.float64), float(kdf), float(kd),
                     float(pm), int(mode), np.ascontiguousarray(env, dtype=np.float64),
                     np.ascontiguousarray(road, dtype=np.float64))
        m = 2 * n + 1
        self.scratch = (np.empty((n, 2)), np.empty((n, 2)), np.empty(n), np.empty(n),
                        np.empty(n), np.empty(m, dtype=np.int64), np.empty(m), np.empty(m),
                        np.empty((10, m)), np.empty((2, m), dtype=np.int64),
                        np.empty((4, m)))
        self.no_parameters = np.zeros((0, 0))  # time_and_gradient's gpar for none

    def __call__(self, o: np.ndarray, eps: float = 0.0) -> tuple[float, np.ndarray]:
        grad = np.empty(o.shape[0])
        t = time_and_gradient(np.ascontiguousarray(o, dtype=np.float64), *self.args,
                              float(eps), *self.scratch, grad, self.no_parameters)
        return t, grad

    def with_parameters(self, o: np.ndarray, eps: float = 0.0
                        ) -> tuple[float, np.ndarray, np.ndarray]:
        """The (smoothed) lap time, its gradient by the offsets and, from the same reverse
        sweep, its derivatives by the vehicle's four numbers per vertex ((4, n), rows
        `PARAMETERS`: see `time_and_gradient`; for eps > 0 with the soft minima's widths held
        fixed). The point mass only: under the car model the rows are NaN."""
        grad = np.empty(o.shape[0])
        gpar = np.empty((len(PARAMETERS), o.shape[0]))
        t = time_and_gradient(np.ascontiguousarray(o, dtype=np.float64), *self.args,
                              float(eps), *self.scratch, grad, gpar)
        return t, grad, gpar


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def _band_solve(L, x):
    """Solve (L L^T) z = x in place, L lower triangular with two subdiagonals stored by rows
    (L[i, 0] = 1 / L_ii, L[i, 1] = L_i,i-1, L[i, 2] = L_i,i-2)."""
    n = x.shape[0]
    for i in range(n):
        a = x[i]
        if i >= 1:
            a -= L[i, 1] * x[i - 1]
        if i >= 2:
            a -= L[i, 2] * x[i - 2]
        x[i] = a * L[i, 0]
    for i in range(n - 1, -1, -1):
        a = x[i]
        if i + 1 < n:
            a -= L[i + 1, 1] * x[i + 1]
        if i + 2 < n:
            a -= L[i + 2, 2] * x[i + 2]
        x[i] = a * L[i, 0]


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def _two_loop(dirn, S, Y, rho, alpha, mask, stored, head, memory, pre, work):
    """L-BFGS two-loop recursion in place on dirn (= -gradient on the free variables), masked
    to the free variables (mask 1.0, held ones 0.0). fastmath (reassociation, so the loops
    vectorise) only here: numba lets a caller's fastmath reach the kernels it calls, which
    would change the lap-time estimate itself in the last bits."""
    n = dirn.shape[0]
    for m in range(stored):
        c = (head - 1 - m) % memory
        a = 0.0
        for i in range(n):
            a += S[c, i] * dirn[i] * mask[i]
        a *= rho[c]
        alpha[c] = a
        for i in range(n):
            dirn[i] -= a * Y[c, i] * mask[i]
    if stored > 0:
        c = (head - 1) % memory
        sy = 0.0
        yy = 0.0
        for i in range(n):
            sy += S[c, i] * Y[c, i]
            yy += Y[c, i] * Y[c, i]
        if pre.shape[0] == n:
            for i in range(n):
                work[i] = Y[c, i] * mask[i]
            _band_solve(pre, work)
            yy = 0.0
            for i in range(n):
                yy += Y[c, i] * work[i] * mask[i]
        if yy > 0.0:
            gamma = sy / yy
        else:  # the last pair's change lies in held variables only: scale as with none
            gn2 = 0.0
            for i in range(n):
                gn2 += dirn[i] * dirn[i]
            gamma = 0.1 / math.sqrt(gn2) if gn2 > 0.0 else 1.0
    else:
        gn2 = 0.0
        for i in range(n):
            gn2 += dirn[i] * dirn[i]
        gamma = 0.1 / math.sqrt(gn2) if gn2 > 0.0 else 1.0  # a first step of 0.1 m
    if pre.shape[0] == n:
        for i in range(n):
            dirn[i] *= mask[i]
        _band_solve(pre, dirn)
        if stored == 0:
            gn2 = 0.0
            for i in range(n):
                gn2 += dirn[i] * dirn[i] * mask[i]
            gamma = 0.1 / math.sqrt(gn2) if gn2 > 0.0 else 1.0
        for i in range(n):
            dirn[i] *= mask[i]
    for i in range(n):
        dirn[i] *= gamma
    for m in range(stored - 1, -1, -1):
        c = (head - 1 - m) % memory
        b = 0.0
        for i in range(n):
            b += Y[c, i] * dirn[i] * mask[i]
        b = alpha[c] - b * rho[c]
        for i in range(n):
            dirn[i] += S[c, i] * b * mask[i]


@njit(cache=True)
def minimize_time(x, lo, hi, r, nrm, dref, mu, kdf, kd, pm, mode, env, road, eps, max_iter,
                  memory,
                  ftol, pre, scratch_p, scratch_gp, k, d, u, vx, f, v, tape, ix, gst, S, Y, rho,
                  mem):
    """Projected L-BFGS on the (smoothed) lap time inside the box lo <= x <= hi, in place.

    Variables at a bound whose gradient pushes outwards are held; the two-loop recursion gives
    the quasi-Newton direction on the others; a backtracking (Armijo) search along the
    projected path, each cut to the minimum of the quadratic through the two values and the
    slope (within 0.1-0.5 of the step), ending where a step would move no offset by 0.1 nm.
    `pre` is the preconditioner's factor (`preconditioner`; an empty array for none): the
    recursion's starting Hessian is gamma M instead of gamma I. The memory (S, Y, rho: the
    pairs; mem: how many are stored and the next slot) is read and left for the next call.
    Stops after max_iter iterations or when the time fell by less than ftol (relative) over
    the last 10 iterations. Returns (value, iterations, evaluations)."""
    n = x.shape[0]
    g = np.empty(n)
    gn = np.empty(n)
    xn = np.empty(n)
    dirn = np.empty(n)
    mask = np.empty(n)  # 1.0 for a free variable, 0.0 for one held at its bound
    alpha = np.zeros(memory)
    work = np.empty(n)
    nopar = np.zeros((0, 0))  # no parameters' adjoints
    for i in range(n):
        x[i] = min(max(x[i], lo[i]), hi[i])
    fx = time_and_gradient(x, r, nrm, dref, mu, kdf, kd, pm, mode, env, road, eps, scratch_p,
                           scratch_gp, k, d, u, vx, f, v, tape, ix, gst, g, nopar)
    evals = 1
    stored = mem[0]
    head = mem[1]
    hist = np.full(10, np.inf)
    it = 0
    while it < max_iter:
        for i in range(n):
            held = (x[i] <= lo[i] and g[i] > 0.0) or (x[i] >= hi[i] and g[i] < 0.0)
            mask[i] = 0.0 if held else 1.0
            dirn[i] = -g[i] * mask[i]
        _two_loop(dirn, S, Y, rho, alpha, mask, stored, head, memory, pre, work)
        slope = 0.0
        for i in range(n):
            dirn[i] *= mask[i]
            slope += g[i] * dirn[i]
        if slope >= 0.0:  # not a descent direction: forget the memory, steepest descent
            stored = 0
            gn2 = 0.0
            for i in range(n):
                dirn[i] = -g[i] * mask[i]
                gn2 += dirn[i] * dirn[i]
            if gn2 == 0.0:
                break
            for i in range(n):
                dirn[i] *= 0.1 / math.sqrt(gn2)
        # projected backtracking search
        step = 1.0
        accepted = False
        big = 0.0
        for i in range(n):
            big = max(big, abs(dirn[i]))
        for _ in range(30):
            if step * big < 1e-10:
                break
            lin = 0.0
            for i in range(n):
                xi = x[i] + step * dirn[i]
                xi = lo[i] if xi < lo[i] else (hi[i] if xi > hi[i] else xi)
                xn[i] = xi
                lin += g[i] * (xi - x[i])
            fn = time_and_gradient(xn, r, nrm, dref, mu, kdf, kd, pm, mode, env, road, eps,
                                   scratch_p, scratch_gp, k, d, u, vx, f, v, tape, ix, gst, gn,
                                   nopar)
            evals += 1
            if fn <= fx + 1e-4 * lin:
                accepted = True
                break
            den = 2.0 * (fn - fx - lin)
            step *= min(0.5, max(0.1, -lin / den if den > 0.0 else 0.5))
        if not accepted:
            if stored == 0:
                break
            stored = 0  # retry from steepest descent
            it += 1
            continue
        sy = 0.0
        ss = 0.0
        for i in range(n):
            S[head, i] = xn[i] - x[i]
            Y[head, i] = gn[i] - g[i]
            sy += S[head, i] * Y[head, i]
            ss += S[head, i] * S[head, i]
        if sy > 1e-12 * ss and ss > 0.0:
            rho[head] = 1.0 / sy
            head = (head + 1) % memory
            stored = min(stored + 1, memory)
        for i in range(n):
            x[i] = xn[i]
            g[i] = gn[i]
        hist[it % 10] = fx
        fx = fn
        it += 1
        old = hist[it % 10]
        if it >= 10 and old - fx <= ftol * abs(fx):
            break
    mem[0] = stored
    mem[1] = head
    return fx, it, evals


def preconditioner(n: int, c: float) -> np.ndarray:
    """The banded Cholesky factor of M = I + c D2^T D2 (D2 the second difference along the
    line, without wrap), as `_band_solve` takes it; an empty array for c = 0."""
    if c <= 0.0 or n < 3:
        return np.zeros((0, 3))
    band = np.zeros((n, 3))  # M[i, i], M[i, i-1], M[i, i-2]
    for j in range(1, n - 1):  # row j of D2: [1, -2, 1] at j-1, j, j+1
        idx = (j - 1, j, j + 1)
        val = (1.0, -2.0, 1.0)
        for a in range(3):
            for b in range(a + 1):
                band[idx[a], a - b] += c * val[a] * val[b]
    band[:, 0] += 1.0
    L = np.zeros((n, 3))
    for i in range(n):
        for k in (2, 1):
            if i - k < 0:
                continue
            v = band[i, k]
            for m in range(k + 1, 3):
                if i - m >= 0 and (i - k) - (i - m) <= 2:
                    v -= L[i, m] * L[i - k, m - k]
            L[i, k] = v / L[i - k, 0]
        d = band[i, 0] - L[i, 1] ** 2 - L[i, 2] ** 2
        L[i, 0] = math.sqrt(d)
    L[:, 0] = 1.0 / L[:, 0]
    return L


class TimeMinimizer:
    """`minimize_time` for one LineProblem, with its scratch arrays and its L-BFGS memory,
    which each call leaves to the next: mintime's stages on one level differ only in the
    smoothing, so a stage starts from the curvature pairs of the last one instead of a
    scaled identity."""

    def __init__(self, problem, memory: int = 10, precondition: float = 0.0) -> None:
        """precondition: c of the preconditioner I + c D2^T D2 (`preconditioner`), 0 for none."""
        self.grad = TimeGradient(problem)
        self.pre = preconditioner(problem.n, precondition)
        lo, hi = problem.bounds
        self.lo = np.ascontiguousarray(lo, dtype=np.float64)
        self.hi = np.ascontiguousarray(hi, dtype=np.float64)
        self.memory = memory
        self.iterations = 0
        self.evaluations = 0
        self.pairs = (np.zeros((memory, problem.n)), np.zeros((memory, problem.n)),
                      np.zeros(memory), np.zeros(2, dtype=np.int64))

    def __call__(self, o: np.ndarray, eps: float, max_iter: int, ftol: float = 1e-9
                 ) -> tuple[np.ndarray, float]:
        x = np.array(o, dtype=np.float64)
        fx, it, ev = minimize_time(x, self.lo, self.hi, *self.grad.args, float(eps),
                                   int(max_iter), int(self.memory), float(ftol),
                                   self.pre, *self.grad.scratch, *self.pairs)
        self.iterations += int(it)
        self.evaluations += int(ev)
        return x, float(fx)
