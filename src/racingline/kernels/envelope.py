"""The car model's g-g-V envelope as the passes read it: lookups in one flat float64 array.

`racingline.envelope.car_envelope` tabulates a car's limits once (docs/model.md, "The car's own
model"); the passes here read them at each vertex instead of the point mass's friction circle:

- `ay_max(gn, v^2)`: the largest steady lateral acceleration (both axles at their lateral
  limit, the driven axle also holding the drag), bilinear in the vertical load per unit mass gn
  and v^2;
- `A^2(gn, v^2, f^2)` and `B^2(gn, v^2, f^2)`: the square of the tyres' largest driving and
  braking force per unit mass (drag not included) while cornering at a_y = f ay_max, trilinear
  in (gn, v^2, f^2): linear in f^2 is exact for a friction ellipse, so the point mass's circle
  is reproduced exactly;
- `F(v^2)`: the engine's drive force per unit mass in the gear an automatic gearbox holds
  (a finer table, linear in v^2);
- the up-shifts' bands (`shift_loss`) and the gearbox's thresholds (`gearbox_step`): a band's
  cost is charged only where the forward pass's gearbox has shifted into it (`shift_charge`).

The track's grip scale s = mu / mu_car at a vertex multiplies the tyre figures (the loads'
transfer is taken as it is at the car's own grip). One flat array (header + tables) keeps the
kernels' signatures to one argument; an empty array means the point mass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .road import RD_C, RD_E, RD_GY, RD_S

# header fields of the flat array
E_NV, E_DV2, E_NG, E_GN0, E_DGN, E_NF, E_MU, E_VTOP2, E_KDF, E_NE, E_DVE, E_AY, E_A2, E_B2, \
    E_FE, E_GI, E_KC, E_TS, E_TB, E_SB, E_IDV2, E_IDVE, E_NGB, E_GUP, E_GDN, E_GRD, E_GRN, \
    E_GTOP, E_AYTOP = range(29)
E_HEADER = 29


@njit(cache=True, inline="always")
def _loc(x, inv_dx, n):
    """Cell index and fraction of x >= 0 on the uniform grid i / inv_dx (n nodes), clipped;
    the third value is 0.0 where x is beyond the grid (no slope there)."""
    t = x * inv_dx
    if t <= 0.0:
        return 0, 0.0, 0.0
    if t >= n - 1:
        return n - 2, 1.0, 0.0
    j = int(t)
    return j, t - j, 1.0


@njit(cache=True, inline="always")
def _loc_g(env, gn):
    """The load's cell: the grid is g_i = E_GN0 + (i - E_GI) E_DGN, so that gn = E_GN0 (g, a
    flat road) is a node exactly and needs no interpolation between load layers."""
    if gn == env[E_GN0]:
        return int(env[E_GI]), 0.0
    n = int(env[E_NG])
    t = (gn - env[E_GN0]) / env[E_DGN] + env[E_GI]
    if t <= 0.0:
        return 0, 0.0
    if t >= n - 1:
        return n - 2, 1.0
    j = int(t)
    return j, t - j


@njit(cache=True, inline="always")
def _cells(env, gn, w):
    """The load's and the speed^2's cells (index, fraction; and whether w is on the grid)."""
    g, tg = _loc_g(env, gn)
    j, tw, inw = _loc(w, env[E_IDV2], int(env[E_NV]))
    return g, tg, j, tw, inw


@njit(cache=True, inline="always")
def _ay_at(env, g, tg, j, tw, inw):
    nv = int(env[E_NV])
    r0 = int(env[E_AY]) + g * nv + j
    s0 = env[r0 + 1] - env[r0]
    lo = env[r0] + tw * s0
    if tg == 0.0:
        return lo, inw * s0 * env[E_IDV2]
    r1 = r0 + nv
    s1 = env[r1 + 1] - env[r1]
    hi = env[r1] + tw * s1
    return lo + tg * (hi - lo), inw * (s0 + tg * (s1 - s0)) * env[E_IDV2]


@njit(cache=True, inline="always")
def ay_max(env, gn, w):
    """(ay_max, d ay_max / d v^2) at load gn and speed^2 w."""
    g, tg, j, tw, inw = _cells(env, gn, w)
    return _ay_at(env, g, tg, j, tw, inw)


@njit(cache=True, inline="always")
def _f2_cell(env, f2):
    """The tyre tables' f^2 grid (nf nodes i / (nf - 1) over [0, 1]): nf, the cell of f2 and
    its fraction."""
    nf = int(env[E_NF])
    t = f2 * (nf - 1)
    i = int(t)
    if i > nf - 2:
        i = nf - 2
    return nf, i, t - i


@njit(cache=True, inline="always")
def _tyre_layer(env, r, nf, tf, tw):
    """One load layer of a squared tyre table, from its cell's corner r: the value bilinear
    in (v^2, f^2) and its slopes along v^2 and f^2 (per cell)."""
    c00 = env[r]
    c01 = env[r + 1]
    c10 = env[r + nf]
    c11 = env[r + nf + 1]
    lo = c00 + tf * (c01 - c00)
    hi = c10 + tf * (c11 - c10)
    return lo + tw * (hi - lo), hi - lo, (c01 - c00) + tw * ((c11 - c10) - (c01 - c00))


@njit(cache=True, inline="always")
def _tyre_at(env, base, g, tg, j, tw, inw, f2):
    nv = int(env[E_NV])
    nf, i, tf = _f2_cell(env, f2)
    inf_ = 1.0
    val = 0.0
    dw = 0.0
    df = 0.0
    for a in range(1 if tg == 0.0 else 2):
        ga = tg if a == 1 else 1.0 - tg
        x, xw, xf = _tyre_layer(env, base + ((g + a) * nv + j) * nf + i, nf, tf, tw)
        val += ga * x
        dw += ga * xw
        df += ga * xf
    return val, inw * dw * env[E_IDV2], inf_ * df * (nf - 1)


@njit(cache=True, inline="always")
def tyre2(env, base, gn, w, f2):
    """(T, dT/dv^2, dT/df^2) of the squared tyre table at `base` (A^2 or B^2), trilinear."""
    g, tg, j, tw, inw = _cells(env, gn, w)
    return _tyre_at(env, base, g, tg, j, tw, inw, f2)


@njit(cache=True, inline="always")
def engine(env, w):
    """(F, dF/dv^2): the engine's drive force per unit mass at speed^2 w."""
    j, t, inside = _loc(w, env[E_IDVE], int(env[E_NE]))
    r = int(env[E_FE]) + j
    s = env[r + 1] - env[r]
    return env[r] + t * s, inside * s * env[E_IDVE]


@njit(cache=True, inline="always")
def load_at(env, gn, kn, w):
    """The vertical load per unit mass the tables are read at: gn plus what the load term
    k_n v^2 adds beyond the car's own downforce (a road's vertical curvature; 0 when flat)."""
    return gn + (kn - env[E_KDF]) * w


@njit(cache=True, inline="always")
def _newton_step(w, phi, slope, lo, hi, tol):
    """One step of Newton's method on a decreasing phi kept in the bracket [lo, hi] (phi >= 0
    at lo): the next w (a bisection where the step leaves the bracket), the new bracket, and
    whether it has converged to tol."""
    if phi >= 0.0:
        lo = w
    else:
        hi = w
    nxt = w - phi / slope if slope < 0.0 else 0.5 * (lo + hi)
    if not (lo < nxt < hi):
        nxt = 0.5 * (lo + hi)
    return nxt, lo, hi, abs(nxt - w) <= tol or hi - lo <= tol


@njit(cache=True)
def car_corner_limit2(k, s, gn, kn, env):
    """(v^2, d v^2 / d|k|) at which |k| v^2 = s ay_max. On a flat road by a bisection over
    the nodes' limiting curvatures (E_KC), then the cell's linear piece; else by Newton's
    method on phi(w) = s ay_max(w) - |k| w kept inside a bracket (bisection where a step
    leaves it). (inf, 0) where the grip outgrows the curvature over the whole grid."""
    ak = abs(k)
    nv = int(env[E_NV])
    dv2 = env[E_DV2]
    wtop = (nv - 1) * dv2
    if gn == env[E_GN0] and kn == env[E_KDF]:
        # a flat road: the curvature each node is the limit of, ay_max(w_j) / w_j (E_KC),
        # falls with w; the crossing is in the first cell whose far node's is below |k| / s
        kc = int(env[E_KC])
        x = ak / s
        if env[kc + nv - 1] >= x:
            return np.inf, 0.0
        lo_j = 0
        hi_j = nv - 1
        while hi_j - lo_j > 1:
            mid = (lo_j + hi_j) >> 1
            if env[kc + mid] >= x:
                lo_j = mid
            else:
                hi_j = mid
        r = int(env[E_AY]) + int(env[E_GI]) * nv + lo_j
        w0 = lo_j * dv2
        p0 = s * env[r] - w0 * ak
        p1 = s * env[r + 1] - (w0 + dv2) * ak
        w = w0 + dv2 * p0 / (p0 - p1)
        den = ak - s * (env[r + 1] - env[r]) / dv2
        return w, (-w / den if den > 0.0 else 0.0)
    a, da = ay_max(env, load_at(env, gn, kn, wtop), wtop)
    if s * a - wtop * ak >= 0.0:
        return np.inf, 0.0
    lo = 0.0
    hi = wtop
    a, da = ay_max(env, load_at(env, gn, kn, 0.0), 0.0)
    w = s * a / ak if ak > 0.0 else wtop
    if w > wtop:
        w = 0.5 * wtop
    tol = 1e-12 * wtop
    for _ in range(60):
        a, da = ay_max(env, load_at(env, gn, kn, w), w)
        w, lo, hi, done = _newton_step(w, s * a - w * ak, s * da - ak, lo, hi, tol)
        if done:
            break
    a, da = ay_max(env, load_at(env, gn, kn, w), w)
    den = ak - s * da
    return w, (-w / den if den > 0.0 else 0.0)


@njit(cache=True, inline="always")
def car_tyre(w, k, s, gn, kn, env, base, delta):
    """(a, da/dv^2, da/dk): the tyres' largest force per unit mass of table `base` at speed^2
    w and curvature k, s sqrt(T) (smoothed as sqrt(T + delta^2) - delta for delta > 0), T read
    at the squared share f^2 = (w k / (s ay_max))^2 of the lateral limit (clipped to 1)."""
    g, tg, j, tw, inw = _cells(env, load_at(env, gn, kn, w), w)
    a, da = _ay_at(env, g, tg, j, tw, inw)
    am = s * a
    f2 = 1.0
    dfw = 0.0
    dfk = 0.0
    if am > 0.0:
        inv = 1.0 / am
        r = w * k * inv
        if r * r < 1.0:
            # f^2 = (w k / (s a))^2: d/dw = 2 w k^2 / am^2 - 2 f^2 a' / a, d/dk = 2 w^2 k / am^2
            f2 = r * r
            dfw = 2.0 * r * k * inv - 2.0 * f2 * da * s * inv
            dfk = 2.0 * r * w * inv
    t, dtw, dtf = _tyre_at(env, base, g, tg, j, tw, inw, f2)
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    root = math.sqrt(t + delta * delta)
    c = 0.5 * s / root
    return s * (root - delta), c * (dtw + dtf * dfw), c * dtf * dfk


@njit(cache=True, inline="always")
def shift_loss(env, w, net, fx, c):
    """(a, da/dnet, da/dfx, da/dv^2, da/dc): the net acceleration `net` (of the drive force fx
    per unit mass) less what the up-shifts cost. After a shift of T_s the car lacks fx T_s of
    speed, regained at `net` in T_s fx / net; over the speeds it gains in T_b after the shift
    (the band table E_SB, 1 inside), net is scaled to net T_b / (T_b + T_s fx / net) so that
    crossing them takes that much longer (the passes cannot resolve the shift itself). `c` in
    [0, 1] (`shift_charge`) is how much of the band the forward pass's gearbox charges here:
    1 after an up-shift into it, 0 where no shift happened (a corner left in the gear it was
    entered in, a speed the band was charged at before)."""
    ts = env[E_TS]
    if ts <= 0.0 or net <= 0.0 or c == 0.0:
        return net, 1.0, 0.0, 0.0, 0.0
    j, t, inside = _loc(w, env[E_IDVE], int(env[E_NE]))
    r0 = int(env[E_SB]) + j
    ds = env[r0 + 1] - env[r0]
    sg = env[r0] + t * ds
    if sg <= 0.0:
        return net, 1.0, 0.0, 0.0, 0.0
    sg0 = sg
    sg = sg0 * c
    tb = env[E_TB]
    den = net * tb + ts * fx
    r = net * net * tb / den
    dr_q = (net * net * tb * tb + 2.0 * net * tb * ts * fx) / (den * den)
    dr_f = -net * net * tb * ts / (den * den)
    return ((1.0 - sg) * net + sg * r, (1.0 - sg) + sg * dr_q, sg * dr_f,
            (r - net) * inside * ds * c * env[E_IDVE], sg0 * (r - net))


@njit(cache=True, inline="always")
def _held(env, w):
    """The gear the gearbox holds at speed^2 w: the number of bands whose start is below."""
    nb = int(env[E_NGB])
    up = int(env[E_GUP])
    h = 0
    while h < nb and w > env[up + h]:
        h += 1
    return h


@njit(cache=True, inline="always")
def gearbox_start(env, w):
    """The gearbox's state (see `gearbox_step`) at speed^2 w with no history (a flying lap's
    first node, a start from rest): the gear it holds there, climbing, nothing to charge."""
    if int(env[E_NGB]) == 0:
        return 0.0, 0.0, 0.0, 0.0
    return 2.0 * _held(env, w), 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def _low(env, g, wlow):
    """wlow as the state keeps it in gear g: 0 once it no longer matters (the next up-shift's
    charge is whole: wlow at least E_GRD m/s below the down-shift speed into g; or g is the
    top gear), so that passes in the same situation have the same state bit for bit."""
    nb = int(env[E_NGB])
    if g >= nb or wlow <= 0.0:
        return 0.0
    vd = math.sqrt(env[int(env[E_GDN]) + g + 1])
    return 0.0 if math.sqrt(wlow) <= vd - env[E_GRD] else wlow


@njit(cache=True, inline="always")
def gearbox_arrive(env, w):
    """The gearbox's state as a flying lap arrives at its slowest vertex, speed^2 w, after
    braking into it (the guess its first lap starts from): descending, in the gear the
    down-shifts have left (the highest whose down-shift speed is below), w its lowest speed.
    The second lap arrives the same way, bit for bit, where the guess is right, and then
    repeats the first from there (the passes stop it early)."""
    nb = int(env[E_NGB])
    if nb == 0:
        return 0.0, 0.0, 0.0, 0.0
    dn = int(env[E_GDN])
    g = nb
    while g > 0 and w < env[dn + g]:
        g -= 1
    return 2.0 * g + 1.0, 0.0, 0.0, _low(env, g, w)


@njit(cache=True, inline="always")
def gearbox_step(env, gd, c0, wmax, wlow, w):
    """The forward pass's gearbox after it reaches speed^2 w, as the simulator's automatic
    (`sim.model`), with its hysteresis: a corner whose slowest speed stays above the
    down-shift speed is left in the gear it was entered in, and its exit costs no shift.

    State: gd = 2 gear + (1 while descending: since a down-shift, no up-shift yet); c0 the
    charge of the band of the last up-shift; wmax the highest speed^2 since that up-shift (the
    band is charged only above it: `shift_charge`); wlow the lowest since the last down-shift.
    Up to the gear held at w once w passes the next band's start (E_GUP, where its smoothed
    charge begins); after a descent the band's charge ramps from 0 at the down-shift speed
    (E_GDN) to 1 at E_GRD m/s below it, so that a corner whose slowest speed crosses the
    down-shift speed changes the lap time continuously; with no descent since (the next gear
    of a climb) it is 1. Down one gear below the gear's down-shift speed (E_GDN:
    `shift_down_rpm`, `shift_down_margin_mps`). What no longer matters is 0 (wmax once the
    band is passed (E_GTOP) or dropped by a down-shift; wlow climbing, or once the charge it
    sets is whole: `_low`), so that two passes in the same situation have the same state bit
    for bit (a flying lap's second lap then repeats its first). Returns (gd, c0, wmax, wlow,
    whether it shifted up, dc0/dwlow: the charge's dependence on the lowest speed^2 it was set
    from)."""
    nb = int(env[E_NGB])
    if nb == 0:
        return gd, c0, wmax, wlow, False, 0.0
    g = int(gd) >> 1
    desc = gd - 2.0 * g
    if g < nb and w > env[int(env[E_GUP]) + g]:
        h = _held(env, w)
        if w > env[int(env[E_GTOP]) + h - 1]:  # already past the band
            return 2.0 * h, 0.0, 0.0, 0.0, True, 0.0
        if desc == 0.0 or wlow <= 0.0:
            return 2.0 * h, 1.0, w, 0.0, True, 0.0
        vl = math.sqrt(wlow)
        x = (math.sqrt(env[int(env[E_GDN]) + g + 1]) - vl) / env[E_GRD]
        if x >= 1.0:
            return 2.0 * h, 1.0, w, 0.0, True, 0.0
        if x <= 0.0:
            return 2.0 * h, 0.0, 0.0, 0.0, True, 0.0
        return 2.0 * h, x, w, 0.0, True, -0.5 / (env[E_GRD] * vl)
    if g > 0 and w < env[int(env[E_GDN]) + g]:
        h = _held(env, w)
        g = h if h > g - 1 else g - 1
        c0 = 0.0
        wmax = 0.0
        desc = 1.0
        wlow = _low(env, g, w)
    elif desc > 0.0 and w < wlow:
        wlow = _low(env, g, w)
    if c0 > 0.0 and w > wmax:
        wmax = w
        if w > env[int(env[E_GTOP]) + g - 1]:  # past the band: nothing left to charge
            c0 = 0.0
            wmax = 0.0
    return 2.0 * g + desc, c0, wmax, wlow, False, 0.0


@njit(cache=True, inline="always")
def shift_charge(env, c0, wmax, w):
    """(c, r, dr/dw, dr/dwmax): the share of the band's cost a step from speed^2 w charges,
    c = c0 r: r is 1 at or above the highest speed since the up-shift and ramps to 0 over
    E_GRN m/s below it (a climb back into speeds whose cost was charged before costs none)."""
    if c0 == 0.0 or w <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    v = math.sqrt(w)
    vm = math.sqrt(wmax)
    x = (v - vm) / env[E_GRN] + 1.0
    if x >= 1.0:
        return c0, 1.0, 0.0, 0.0
    if x <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    k = 0.5 / env[E_GRN]
    return c0 * x, x, k / v, -k / vm


@njit(cache=True, inline="always")
def _net_drive(env, w, at, kd, c):
    """min(engine, the tyres' at) minus drag at speed^2 w, less the share c of the up-shift
    band's cost (`shift_loss`)."""
    fe, _ = engine(env, w)
    fx = fe if fe < at else at
    a, _, _, _, _ = shift_loss(env, w, fx - kd * w, fx, c)
    return a


@njit(cache=True, inline="always")
def car_accel(w, k, s, gn, kn, kd, env, c):
    """The car's largest forward acceleration: min(engine, tyres) minus drag, less the share c
    of its up-shift band's cost (`shift_loss`, `shift_charge`)."""
    at, _, _ = car_tyre(w, k, s, gn, kn, env, int(env[E_A2]), 0.0)
    return _net_drive(env, w, at, kd, c)


@njit(cache=True, inline="always")
def car_brake(w, k, s, gn, kn, kd, env):
    """The car's largest deceleration: the tyres' (and brakes') force plus drag."""
    bt, _, _ = car_tyre(w, k, s, gn, kn, env, int(env[E_B2]), 0.0)
    return bt + kd * w


@njit(cache=True, inline="always")
def _cells3(env, gn, w):
    """`_cells` with the load's cell always spanning two layers (no snap to E_GN0: the value
    is the same) and a sixth value: 1.0 where gn is inside the load grid (the tables have a
    load slope there), else 0.0."""
    n = int(env[E_NG])
    t = (gn - env[E_GN0]) / env[E_DGN] + env[E_GI]
    inl = 1.0
    if t <= 0.0:
        g, tg, inl = 0, 0.0, 0.0
    elif t >= n - 1:
        g, tg, inl = n - 2, 1.0, 0.0
    else:
        g = int(t)
        tg = t - g
    j, tw, inw = _loc(w, env[E_IDV2], int(env[E_NV]))
    return g, tg, j, tw, inw, inl


@njit(cache=True, inline="always")
def _ay3(env, g, tg, j, tw, inw, inl):
    """(ay_max, its partial by v^2, its partial by the load) in the cells of `_cells3`."""
    nv = int(env[E_NV])
    r0 = int(env[E_AY]) + g * nv + j
    r1 = r0 + nv
    s0 = env[r0 + 1] - env[r0]
    s1 = env[r1 + 1] - env[r1]
    lo = env[r0] + tw * s0
    hi = env[r1] + tw * s1
    return (lo + tg * (hi - lo), inw * (s0 + tg * (s1 - s0)) * env[E_IDV2],
            inl * (hi - lo) / env[E_DGN])


@njit(cache=True, inline="always")
def _tyre3(env, base, g, tg, j, tw, inw, inl, f2):
    """(T, dT/dv^2, dT/df^2, dT/dload) of the squared tyre table `base` in the cells of
    `_cells3` (both load layers read)."""
    nv = int(env[E_NV])
    nf, i, tf = _f2_cell(env, f2)
    val = 0.0
    dw = 0.0
    df = 0.0
    lay = 0.0
    for a in range(2):
        ga = tg if a == 1 else 1.0 - tg
        x, xw, xf = _tyre_layer(env, base + ((g + a) * nv + j) * nf + i, nf, tf, tw)
        val += ga * x
        lay += x if a == 1 else -x
        dw += ga * xw
        df += ga * xf
    return val, inw * dw * env[E_IDV2], df * (nf - 1), inl * lay / env[E_DGN]


@njit(cache=True, inline="always")
def car_tyre3(w, ay, s, gn, kn, env, base, delta):
    """`car_tyre` on a 3-D road: the tyres' largest force per unit mass of table `base` at
    speed^2 w while they give the lateral force ay (signed; the banking's gravity included),
    under the load gn + (kn - k_df) v^2 the tables are read at (kn with the banking's share).
    Returns (a, da/dw, da/day, da/dload): w at fixed ay and load, for the adjoint to chain."""
    g, tg, j, tw, inw, inl = _cells3(env, load_at(env, gn, kn, w), w)
    a, da, dal = _ay3(env, g, tg, j, tw, inw, inl)
    am = s * a
    f2 = 1.0
    dfw = 0.0
    dfy = 0.0
    dfa = 0.0  # d f^2 / d ay_max
    if am > 0.0:
        inv = 1.0 / am
        r = ay * inv
        if r * r < 1.0:
            f2 = r * r
            dfw = -2.0 * f2 * da * s * inv
            dfy = 2.0 * r * inv
            dfa = -2.0 * f2 / a if a > 0.0 else 0.0
    t, dtw, dtf, dtl = _tyre3(env, base, g, tg, j, tw, inw, inl, f2)
    if t <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    root = math.sqrt(t + delta * delta)
    c = 0.5 * s / root
    return (s * (root - delta), c * (dtw + dtf * dfw), c * dtf * dfy,
            c * (dtl + dtf * dfa * dal))


@njit(cache=True)
def car_accel3(w, ay, s, gn, kn, kd, env, c):
    """`car_accel` on a 3-D road (lateral force ay, `car_tyre3`); gravity along the path is
    the caller's."""
    at, _, _, _ = car_tyre3(w, ay, s, gn, kn, env, int(env[E_A2]), 0.0)
    return _net_drive(env, w, at, kd, c)


@njit(cache=True)
def car_brake3(w, ay, s, gn, kn, kd, env):
    """`car_brake` on a 3-D road (lateral force ay, `car_tyre3`)."""
    bt, _, _, _ = car_tyre3(w, ay, s, gn, kn, env, int(env[E_B2]), 0.0)
    return bt + kd * w


@njit(cache=True, inline="always")
def _piece3(env, w, a, b, s, gn, l1):
    """The piece of phi(w) = s ay_max(gn + l1 w, w) - |w a + b| (the grip a 3-D road's
    cornering limit leaves, `car_corner_limit3`) that holds at w: phi = c0 + c1 w + c2 w^2 on
    [wa, wb], where the speed^2 cell, the load's cell (or its clip beyond the load grid) and
    the side of w a + b stay those of w (bilinear in load and speed^2, the load linear in w:
    a quadratic). Also the sign of w a + b and the table's load slope d ay_max / d load =
    e0 + e1 w on the piece (0 where the load is clipped)."""
    nv = int(env[E_NV])
    dv2 = env[E_DV2]
    j, _, _ = _loc(w, env[E_IDV2], nv)
    wa = j * dv2
    wb = wa + dv2
    # the load's cell: t = t0 + t1 w on the load grid (`_cells3`)
    dgn = env[E_DGN]
    ng = int(env[E_NG])
    t0 = (gn - env[E_GN0]) / dgn + env[E_GI]
    t1 = l1 / dgn
    t = t0 + t1 * w
    if t <= 0.0:
        g, g0, g1, inl, ta, tb = 0, 0.0, 0.0, 0.0, -np.inf, 0.0
    elif t >= ng - 1:
        g, g0, g1, inl, ta, tb = ng - 2, 1.0, 0.0, 0.0, ng - 1.0, np.inf
    else:
        g = int(t)
        g0, g1, inl, ta, tb = t0 - g, t1, 1.0, float(g), g + 1.0
    if t1 > 0.0:
        wa = max(wa, (ta - t0) / t1)
        wb = min(wb, (tb - t0) / t1)
    elif t1 < 0.0:
        wa = max(wa, (tb - t0) / t1)
        wb = min(wb, (ta - t0) / t1)
    sg = 1.0 if w * a + b >= 0.0 else -1.0
    if a != 0.0:
        if (a > 0.0) == (sg > 0.0):
            wa = max(wa, -b / a)
        else:
            wb = min(wb, -b / a)
    # ay_max = lo + tg (hi - lo), lo and hi linear in tw = w / dv2 - j, tg = g0 + g1 w
    idv2 = env[E_IDV2]
    r0 = int(env[E_AY]) + g * nv + j
    r1 = r0 + nv
    s0 = env[r0 + 1] - env[r0]
    s1 = env[r1 + 1] - env[r1]
    lo0 = env[r0] - j * s0
    hi0 = env[r1] - j * s1
    lo1 = s0 * idv2
    d0 = hi0 - lo0
    d1 = (s1 - s0) * idv2
    c0 = s * (lo0 + g0 * d0) - sg * b
    c1 = s * (lo1 + g0 * d1 + g1 * d0) - sg * a
    c2 = s * g1 * d1
    return c0, c1, c2, wa, wb, sg, inl * d0 / dgn, inl * d1 / dgn


@njit(cache=True, inline="always")
def _falling_root(c0, c1, c2):
    """The root of c0 + c1 w + c2 w^2 where it falls (its slope -sqrt(D) < 0), written so
    that it does not cancel; nan where there is none."""
    disc = c1 * c1 - 4.0 * c0 * c2
    if disc < 0.0:
        return np.nan
    q = math.sqrt(disc)
    if c1 <= 0.0:
        den = q - c1
        return 2.0 * c0 / den if den > 0.0 else np.nan
    return (-c1 - q) / (2.0 * c2) if c2 != 0.0 else np.nan


@njit(cache=True)
def car_corner_limit3(k, s, gn, kn, env, road, i):
    """(w, dw/dk): the car's cornering limit's speed^2 on a 3-D road, vertex i of `road`
    (`kernels.road`): the largest w with |w a + b| = s ay_max(load(w), w), a = k C
    + E and b = GY the lateral force's terms, the load gn + (kn - k S - k_df) w. The grip
    left, phi(w), is a quadratic on each piece (`_piece3`), so the limit is the falling root
    of the piece it lies in, exact to rounding whatever the start; the pieces are searched
    from the secant through the grid's ends, each next guess the root of the last piece's
    quadratic, in a bracket (a bisection where a guess leaves it). (inf, 0) where the grip
    outgrows the demand over the whole grid; 0 where even at rest it does not hold the car
    (a banking steeper than the grip)."""
    cc = road[RD_C, i]
    ss = road[RD_S, i]
    a = k * cc + road[RD_E, i]
    b = road[RD_GY, i]
    l1 = kn - k * ss - env[E_KDF]
    wtop = (int(env[E_NV]) - 1) * env[E_DV2]
    if abs(wtop * a + b) <= s * env[E_AYTOP]:  # within the least grip at the top speed
        return np.inf, 0.0
    c0, c1, c2, _, _, _, _, _ = _piece3(env, wtop, a, b, s, gn, l1)
    top = c0 + wtop * (c1 + wtop * c2)
    if top >= 0.0:
        return np.inf, 0.0
    guess = _falling_root(c0, c1, c2)
    c0, _, _, _, _, _, _, _ = _piece3(env, 0.0, a, b, s, gn, l1)
    if c0 < 0.0:
        return 0.0, 0.0
    lo = 0.0
    hi = wtop
    w = guess if 0.0 < guess < wtop else wtop * c0 / (c0 - top)
    tol = 1e-12 * wtop
    for _ in range(100):
        c0, c1, c2, wa, wb, sg, e0, e1 = _piece3(env, w, a, b, s, gn, l1)
        if c0 + w * (c1 + w * c2) >= 0.0:
            lo = w
        else:
            hi = w
        r = _falling_root(c0, c1, c2)
        if wa - tol <= r <= wb + tol and lo - tol <= r <= hi + tol:
            # the limit; its partial by k from phi's: -(d phi / dk) / (d phi / dw)
            dw = c1 + 2.0 * c2 * r
            dk = -sg * r * cc - s * (e0 + e1 * r) * ss * r
            return r, (-dk / dw if dw < 0.0 else 0.0)
        w = r if lo < r < hi else 0.5 * (lo + hi)
        if hi - lo <= tol:
            break
    # no piece's root inside it (phi not continuous to rounding at a piece's end): the
    # bracket's point
    c0, c1, c2, _, _, sg, e0, e1 = _piece3(env, w, a, b, s, gn, l1)
    dw = c1 + 2.0 * c2 * w
    dk = -sg * w * cc - s * (e0 + e1 * w) * ss * w
    return w, (-dk / dw if dw < 0.0 else 0.0)
