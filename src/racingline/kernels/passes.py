"""The speed profile's passes (thesis 2.13-2.17, 3.2, 3.3, 5.5, 5.6) and a line's time.

The load per unit mass at vertex i is g_n[i] + k_n[i] v^2: on a flat road g_n = g and k_n =
k_df (the thesis's downforce, 2.12); a road's vertical curvature kappa_z adds to k_n (a crest
unloads the car, a dip loads it). At speed^2 v2 and curvature |kappa|:

- a_grip = mu (g_n + k_n v2) (2.13); v_lim^2 = mu g_n / (|kappa| - mu k_n) in closed form from
  v2 |kappa| = a_grip (3.2), no limit where the load grows faster than the curvature needs, and
  never above the vertex's speed cap;
- forward: v_{i+1}^2 = min(v_lim,i+1^2, v_i^2 + 2 d_i a_a), a_a = min(P/(m v_i) - k_d v_i^2,
  a_grip,t(v_i, kappa_i)) (2.16), a_grip,t = sqrt(a_grip^2 - (v^2 kappa)^2) (2.15);
- backward: v_i^2 = min(v_i^2, v_{i+1}^2 + 2 d_i (a_grip,t(v_{i+1}, kappa_{i+1}) + k_d v_{i+1}^2))
  (2.17, 3.3);
- t = sum 2 d_i / (v_i + v_{i+1}) (5.5, 5.6).

Modes (ids of `laptime.MODES`): 0 flying (the periodic profile of a lap driven after itself:
both passes run two laps from the slowest point, starting at its limit or at the drag-limited
top speed if that is lower, and keep the second, stopping early once it repeats the first),
1 standing (at rest at point 0; the clock stops back at point 0), 2 open (from rest, no
wrap-around).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..vehicle import G
from .envelope import (
    E_MU,
    E_VTOP2,
    car_accel,
    car_accel3,
    car_brake,
    car_brake3,
    car_corner_limit2,
    car_corner_limit3,
    gearbox_arrive,
    gearbox_start,
    gearbox_step,
    shift_charge,
)
from .geometry import geometry
from .road import RD_C, RD_E, RD_GN, RD_GT, RD_GY, RD_KV, RD_S, RD_SEC


@njit(cache=True, inline="always")
def grip_t(v2, k, mu, g, kl):
    """Tangential grip left at speed^2 v2 and curvature |k| (2.15) under the load g + kl v2."""
    ag = mu * (g + kl * v2)
    an = v2 * k
    x = ag * ag - an * an
    return math.sqrt(x) if x > 0.0 else 0.0


@njit(cache=True, inline="always")
def accel(v2, k, mu, g, kl, kd, pm):
    """Largest forward acceleration a_a (2.16) with constant-power drive (5.4)."""
    at = grip_t(v2, k, mu, g, kl)
    if v2 > 0.0:
        drive = pm / math.sqrt(v2) - kd * v2
        return drive if drive < at else at
    return at


@njit(cache=True, inline="always")
def brake(v2, k, mu, g, kl, kd):
    """Largest braking deceleration |a_b| (2.17): grip plus drag."""
    return grip_t(v2, k, mu, g, kl) + kd * v2


@njit(cache=True, inline="always")
def corner_limit2(k, mu, g, kl):
    """The cornering limit's speed^2 (3.2): v2 |k| = mu (g + kl v2); inf where none."""
    den = abs(k) - mu * kl
    return mu * g / den if den > 1e-12 else np.inf


@njit(cache=True, inline="always")
def top_speed2(kd, pm):
    """Drag-limited top speed^2, (P / (m k_d))^(2/3); inf without drag."""
    return (pm / kd) ** (2.0 / 3.0) if kd > 0.0 else np.inf


@njit(cache=True, inline="always")
def forward_step(cur, lim, k, mu, di, g, kl, kd, pm, vtop2, env, c0, wmax):
    """v_{i+1}^2 from v_i^2 = cur: min(v_lim,i+1^2, cur + 2 d_i a_a) (k, mu, load at point i).
    Below the drag-limited top speed the point mass's a_a >= 0, so cur >= lim is clipped
    without computing a_a; the car's (env not empty: `kernels.envelope`) is computed always,
    as its a_a may be below 0 (the speed a corner's drag takes), with the share of its shift
    band's cost that the gearbox's state at point i (c0, wmax: `forward_state`) charges
    (`kernels.envelope.shift_charge`)."""
    if env.shape[0] > 0:
        c, _, _, _ = shift_charge(env, c0, wmax, cur)
        a = car_accel(cur, abs(k), mu / env[E_MU], g, kl, kd, env, c)
        nxt = cur + 2.0 * di * a
        if nxt < 0.0:
            nxt = 0.0
        return lim if lim < nxt else nxt
    if cur >= lim and cur <= vtop2:
        return lim
    nxt = cur + 2.0 * di * accel(cur, abs(k), mu, g, kl, kd, pm)
    return lim if lim < nxt else nxt


@njit(cache=True, inline="always")
def forward_state(env, gd, c0, wmax, wlow, w):
    """The car's gearbox after a forward step reaches speed^2 w
    (`kernels.envelope.gearbox_step`: gear and descent, the band's charge, the highest and
    the lowest speed^2 it remembers); the point mass, env empty, has none."""
    if env.shape[0] > 0:
        gd, c0, wmax, wlow, _, _ = gearbox_step(env, gd, c0, wmax, wlow, w)
    return gd, c0, wmax, wlow


@njit(cache=True, inline="always")
def start_state(env, w):
    """The gearbox's state with no history at speed^2 w (the point mass: none)."""
    if env.shape[0] > 0:
        return gearbox_start(env, w)
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def arrive_state(env, w):
    """The gearbox's state a flying lap starts its slowest vertex in (`gearbox_arrive`)."""
    if env.shape[0] > 0:
        return gearbox_arrive(env, w)
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def same_state(gs, j, gd, c0, wmax, wlow):
    """Is the gearbox's state at point j (the rows of gs) bit for bit this one?"""
    return gs[0, j] == gd and gs[1, j] == c0 and gs[2, j] == wmax and gs[3, j] == wlow


@njit(cache=True, inline="always")
def get_state(gs, j):
    """The gearbox's state stored at point j (the rows of gs: `put_state`)."""
    return gs[0, j], gs[1, j], gs[2, j], gs[3, j]


@njit(cache=True, inline="always")
def put_state(gs, j, gd, c0, wmax, wlow):
    gs[0, j] = gd
    gs[1, j] = c0
    gs[2, j] = wmax
    gs[3, j] = wlow


@njit(cache=True, inline="always")
def copy_state(dst, i, src, j):
    """dst's state at point i becomes src's at point j."""
    for row in range(4):
        dst[row, i] = src[row, j]


@njit(cache=True, inline="always")
def backward_step(cur, cap, k, mu, di, g, kl, kd, env):
    """v_i^2 from v_{i+1}^2 = cur: min(cap, cur + 2 d_i |a_b|) (k, mu, load at point i+1);
    braking only adds speed going backwards, so cur >= cap is clipped without computing |a_b|."""
    if cur >= cap:
        return cap
    if env.shape[0] > 0:
        prv = cur + 2.0 * di * car_brake(cur, abs(k), mu / env[E_MU], g, kl, kd, env)
    else:
        prv = cur + 2.0 * di * brake(cur, abs(k), mu, g, kl, kd)
    return cap if cap < prv else prv


@njit(cache=True, inline="always")
def vertex_limit2(k, mu, g, kl, env):
    """The cornering limit's speed^2 of the model: the point mass's (3.2) or, env not empty,
    the car's (|k| v^2 = ay_max of its envelope)."""
    if env.shape[0] > 0:
        u, _ = car_corner_limit2(k, mu / env[E_MU], g, kl, env)
        return u
    return corner_limit2(k, mu, g, kl)


@njit(cache=True, inline="always")
def model_top_speed2(kd, pm, env):
    """The top speed^2: the point mass's drag limit or the car's (engine and gearing)."""
    return env[E_VTOP2] if env.shape[0] > 0 else top_speed2(kd, pm)


@njit(cache=True, inline="always")
def demand3(w, k, road, i):
    """The lateral force per unit mass (signed, to the left) the tyres give on a 3-D road at
    speed^2 w and ground curvature k (signed): w (k C + E) + GY."""
    return w * (k * road[RD_C, i] + road[RD_E, i]) + road[RD_GY, i]


@njit(cache=True, inline="always")
def load3(kl, k, road, i):
    """The load's term per v^2 on a 3-D road at ground curvature k (signed): k_n less the
    share of the curvature's acceleration that pushes off the road's normal, k S (a turn
    towards the low side of the banking loads the car)."""
    return kl - k * road[RD_S, i]


@njit(cache=True, inline="always")
def grip_t3(v2, ay, mu, g, kl):
    """Tangential grip left at speed^2 v2 with lateral force ay under the load g + kl v2
    (2.15 on a 3-D road)."""
    ag = mu * (g + kl * v2)
    x = ag * ag - ay * ay
    return math.sqrt(x) if x > 0.0 else 0.0


@njit(cache=True)
def corner_limit3(k, mu, g, kl, road, i):
    """The point mass's cornering limit's speed^2 on a 3-D road: the largest w with
    |w (k C + E) + GY| <= mu (g + (kl - k S) w), each side of the absolute value a linear
    bound (3.2 with banking); inf where neither bounds it."""
    a = k * road[RD_C, i] + road[RD_E, i]
    b = road[RD_GY, i]
    kn = load3(kl, k, road, i)
    ub = np.inf
    for sg in (1.0, -1.0):
        c = sg * a - mu * kn
        r = mu * g - sg * b
        if c > 1e-12:
            x = r / c if r > 0.0 else 0.0
            if x < ub:
                ub = x
    return ub


@njit(cache=True)
def vertex_limit3(k, mu, g, kl, env, road, i):
    """`vertex_limit2` on a 3-D road (vertex i of `road`)."""
    if env.shape[0] > 0:
        u, _ = car_corner_limit3(k, mu / env[E_MU], g, kl, env, road, i)
        return u
    return corner_limit3(k, mu, g, kl, road, i)


@njit(cache=True)
def forward_step3(cur, lim, k, mu, di, g, kl, kd, pm, env, c0, wmax, road, i):
    """`forward_step` on a 3-D road (the segment from vertex i, di its 3-D length): the
    lateral force and the load of the banking (`demand3`, `load3`), and gravity along the
    path taken from the acceleration; computed always, as a climb may slow the car."""
    ay = demand3(cur, k, road, i)
    kn = load3(kl, k, road, i)
    if env.shape[0] > 0:
        c, _, _, _ = shift_charge(env, c0, wmax, cur)
        a = car_accel3(cur, ay, mu / env[E_MU], g, kn, kd, env, c)
    else:
        a = grip_t3(cur, ay, mu, g, kn)
        if cur > 0.0:
            drive = pm / math.sqrt(cur) - kd * cur
            a = drive if drive < a else a
    nxt = cur + 2.0 * di * (a - road[RD_GT, i])
    if nxt < 0.0:
        nxt = 0.0
    return lim if lim < nxt else nxt


@njit(cache=True)
def backward_step3(cur, cap, k, mu, di, g, kl, kd, env, road, j):
    """`backward_step` on a 3-D road (at vertex j, the segment's end): braking plus drag plus
    gravity along the path (a climb helps the brakes)."""
    if cur >= cap:
        return cap
    ay = demand3(cur, k, road, j)
    kn = load3(kl, k, road, j)
    if env.shape[0] > 0:
        b = car_brake3(cur, ay, mu / env[E_MU], g, kn, kd, env)
    else:
        b = grip_t3(cur, ay, mu, g, kn) + kd * cur
    prv = cur + 2.0 * di * (b + road[RD_GT, j])
    if prv < 0.0:
        prv = 0.0
    return cap if cap < prv else prv


@njit(cache=True)
def road_load(n, kdf, road):
    """The load terms and no speed cap: the flat road's (`flat_load`) or, road not empty, its
    normal gravity g_n = GN and k_n = k_df + KV at each vertex."""
    if road.shape[0] == 0:
        return flat_load(n, kdf)
    return road[RD_GN].copy(), kdf + road[RD_KV], np.full(n, np.inf)


@njit(cache=True)
def road_lengths(d, road):
    """The segments' lengths along the road: d itself on a flat road, else d times SEC (the
    passes and the time sum take a 3-D road's path lengths)."""
    if road.shape[0] == 0:
        return d
    return d * road[RD_SEC]


@njit(cache=True)
def flat_load(n, kdf):
    """The flat road's load terms and no speed cap: g_n = g, k_n = k_df, cap2 = inf."""
    return np.full(n, G), np.full(n, kdf), np.full(n, np.inf)


@njit(cache=True)
def speed_profile(k, d, mu, g_n, k_n, cap2, kd, pm, mode, v2, vlim2, fwd, gs, env, road):
    """Fill v2 (speed^2 at each point) for curvature k, segments d, grip mu, the load
    g_n + k_n v^2 per unit mass and the speed^2 cap cap2 at each point (arrays), under the
    point mass (env empty) or the car's envelope `env` (`kernels.envelope`).

    mode 0 flying, 1 standing, 2 open; vlim2 and fwd are scratch (fwd ends as the forward
    pass's profile); gs (4, n) receives the car's gearbox state at each point after the
    forward pass (`forward_state`), which a window of the forward pass restarts from.
    `road` (`RD_ROWS`, n) is a 3-D road's orientation terms (empty: flat; then d are its
    path lengths, `road_lengths`, and g_n, k_n its loads, `road_load`).
    Returns the end speed^2 (the point after the last segment: point 0 again for standing,
    unused otherwise)."""
    n = k.shape[0]
    road3 = road.shape[0] > 0
    start = 0
    for i in range(n):
        if road3:
            lim = vertex_limit3(k[i], mu[i], g_n[i], k_n[i], env, road, i)
        else:
            lim = vertex_limit2(k[i], mu[i], g_n[i], k_n[i], env)
        vlim2[i] = lim if lim < cap2[i] else cap2[i]
        if vlim2[i] < vlim2[start]:
            start = i
    vtop2 = model_top_speed2(kd, pm, env)
    if mode == 0:
        # the periodic profile is at most the slowest limit and the drag-limited top speed
        cur = vlim2[start] if vlim2[start] < vtop2 else vtop2
        gd, c0, wmax, wlow = arrive_state(env, cur)
        # forward, lap 1 then lap 2 until it repeats lap 1 (speed and gearbox)
        for lap in range(2):
            for s in range(n):
                i = start + s
                if i >= n:
                    i -= n
                j = i + 1 if i + 1 < n else 0
                if road3:
                    nxt = forward_step3(cur, vlim2[j], k[i], mu[i], d[i], g_n[i], k_n[i], kd,
                                        pm, env, c0, wmax, road, i)
                else:
                    nxt = forward_step(cur, vlim2[j], k[i], mu[i], d[i], g_n[i], k_n[i], kd,
                                       pm, vtop2, env, c0, wmax)
                gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, nxt)
                if lap == 1 and nxt == v2[j] and same_state(gs, j, gd, c0, wmax, wlow):
                    break
                v2[j] = nxt
                put_state(gs, j, gd, c0, wmax, wlow)
                cur = nxt
        # backward, the same way, capped by the forward profile (kept in fwd)
        for i in range(n):
            fwd[i] = v2[i]
        cur = fwd[start]
        for lap in range(2):
            for s in range(n):
                j = start - s
                if j < 0:
                    j += n
                i = j - 1 if j > 0 else n - 1
                if road3:
                    prv = backward_step3(cur, fwd[i], k[j], mu[j], d[i], g_n[j], k_n[j], kd,
                                         env, road, j)
                else:
                    prv = backward_step(cur, fwd[i], k[j], mu[j], d[i], g_n[j], k_n[j], kd,
                                        env)
                if lap == 1 and prv == v2[i]:
                    break
                v2[i] = prv
                cur = prv
        return v2[start]
    # standing start on a closed line (end = point 0 again) or an open stage from rest
    closed = mode == 1
    m = n if closed else n - 1  # number of segments driven
    v2[0] = 0.0
    cur = 0.0
    gd, c0, wmax, wlow = start_state(env, 0.0)
    put_state(gs, 0, gd, c0, wmax, wlow)
    for q in range(m):
        j = q + 1 if q + 1 < n else 0
        if road3:
            cur = forward_step3(cur, vlim2[j], k[q], mu[q], d[q], g_n[q], k_n[q], kd, pm, env,
                                c0, wmax, road, q)
        else:
            cur = forward_step(cur, vlim2[j], k[q], mu[q], d[q], g_n[q], k_n[q], kd, pm, vtop2,
                               env, c0, wmax)
        gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, cur)
        if q + 1 < n:
            v2[q + 1] = cur
            put_state(gs, q + 1, gd, c0, wmax, wlow)
    end = cur
    for i in range(n):
        fwd[i] = v2[i]
    cur = end
    for q in range(m - 1, -1, -1):
        j = q + 1 if q + 1 < n else 0
        if road3:
            cur = backward_step3(cur, v2[q], k[j], mu[j], d[q], g_n[j], k_n[j], kd, env, road,
                                 j)
        else:
            cur = backward_step(cur, v2[q], k[j], mu[j], d[q], g_n[j], k_n[j], kd, env)
        v2[q] = cur
    return end


@njit(cache=True)
def segment_times(v2, d, mode, end2, t):
    """Fill t with the time of each segment (5.6); return their sum (5.5)."""
    n = v2.shape[0]
    m = n - 1 if mode == 2 else n
    total = 0.0
    vi = math.sqrt(v2[0])
    for i in range(m):
        if i + 1 < n:
            vj = math.sqrt(v2[i + 1])
        else:
            vj = math.sqrt(end2) if mode == 1 else math.sqrt(v2[0])
        ti = 2.0 * d[i] / (vi + vj)
        t[i] = ti
        total += ti
        vi = vj
    return total


@njit(cache=True)
def lap_time_kernel(p, mu, kdf, kd, pm, mode, env, road):
    """The lap time only (the optimizers' fitness), point mass (env empty) or car, on a flat
    road or a 3-D one (`road`): one call, no Python overhead."""
    n = p.shape[0]
    k = np.empty(n)
    d = np.empty(n)
    v2 = np.empty(n)
    vlim2 = np.empty(n)
    t = np.empty(n)
    gs = np.empty((4, n))
    geometry(p, mode != 2, k, d)
    d = road_lengths(d, road)
    g_n, k_n, cap2 = road_load(n, kdf, road)
    end2 = speed_profile(k, d, mu, g_n, k_n, cap2, kd, pm, mode, v2, vlim2, t, gs, env, road)
    return segment_times(v2, d, mode, end2, t)
