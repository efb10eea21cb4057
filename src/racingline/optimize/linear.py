"""The thesis's linear algorithm (5.4.1) with its resolution scheme (5.10).

A coordinate search: each vertex in turn tries its offset one step left and one step right
(clamped to the bounds 5.3) and keeps the better if it beats the current line; sweeps repeat
until none moves, then the step halves, down to a minimum step. The resolution scheme first
solves a track with every other vertex removed (recursively), then puts the removed vertices
back at the mean of their neighbours' offsets (5.10) and goes on at full resolution.

Speed: a move of P_i changes only d_{i-1}, d_i and kappa_{i-1..i+1}, so each trial updates
those five numbers in place (no full geometry pass); the local objectives (length, curvature,
angles) then change by the difference of those terms alone, O(1) per trial. The lap time is
global in principle, but a move changes the speed profile only near it: the forward pass is
rerun from P_{i-1} until it meets the old profile again past P_{i+1} (from there every input
is unchanged, so it stays equal), the backward pass from the end of that window down until it
meets the old one, and only the segment times in between are summed again. The decisions, and
so the lines, are bit for bit those of full re-evaluation (`incremental=False`, kept for the
tests that check exactly that), at a fraction of the cost. Each sweep starts from an exact full
evaluation, so the running total never drifts. The step ends when a sweep moves nothing (the
thesis's rule) or gains less than `sweep_tol` of the objective.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import InputError
from ..kernels import (
    backward_step,
    backward_step3,
    copy_state,
    forward_state,
    forward_step,
    forward_step3,
    geometry,
    get_state,
    kappa,
    model_top_speed2,
    put_state,
    road_lengths,
    road_load,
    same_state,
    segment,
    segment_times,
    speed_profile,
    start_state,
    vertex_limit2,
    vertex_limit3,
)
from ..kernels.road import RD_GN, RD_KV, RD_SEC
from ..objectives import TIME, local_term, objective_from_geometry
from ..vehicle import G
from .result import LIMIT, MethodResult, Progress, ProgressCallback

#: a trial must improve the objective by more than this fraction to count as a move, so that
#: rounding noise can never make the search cycle
REL_TOL = 1e-12


@njit(cache=True, inline="always")
def _place(p, r, nrm, i, o):
    p[i, 0] = r[i, 0] + o * nrm[i, 0]
    p[i, 1] = r[i, 1] + o * nrm[i, 1]


@njit(cache=True, inline="always")
def _trial_offset(o0, sgn, step, lo, hi):
    """o0 moved one step in direction sgn, clamped to [lo, hi] (5.4.1)."""
    on = o0 + sgn * step
    if on < lo:
        return lo
    if on > hi:
        return hi
    return on


@njit(cache=True)
def _update_local(p, i, k, d, closed):
    """Refresh d_{i-1}, d_i and kappa_{i-1}, kappa_i, kappa_{i+1} after P_i moved."""
    n = p.shape[0]
    h = i - 1 if i > 0 else n - 1
    j = i + 1 if i + 1 < n else 0
    d[h] = segment(p, h, i)
    d[i] = segment(p, i, j)
    for q in (h, i, j):
        qh = q - 1 if q > 0 else n - 1
        qj = q + 1 if q + 1 < n else 0
        if not closed and (q == 0 or q == n - 1):
            k[q] = 0.0
        else:
            k[q] = kappa(p, qh, q, qj, d[qh], d[q])


@njit(cache=True)
def sweep(r, nrm, lo, hi, o, step, obj, closed, mu, kdf, kd, pm, mode, p, k, d, v2, vlim2, t,
          cur, env, road):
    """One pass of the linear algorithm over all vertices; returns (objective, moves, trials).

    p, k, d hold the current line's points, curvature and segments and are kept up to date."""
    n = o.shape[0]
    moves = 0
    trials = 0
    for i in range(n):
        o0 = o[i]
        best = cur
        best_o = o0
        base_local = 0.0
        if obj != TIME:
            base_local = local_term(p, k, d, i, obj, closed)
        for sgn in (-1.0, 1.0):
            on = _trial_offset(o0, sgn, step, lo[i], hi[i])
            if on == o0:
                continue
            _place(p, r, nrm, i, on)
            _update_local(p, i, k, d, closed)
            trials += 1
            if obj == TIME:
                val = objective_from_geometry(p, k, d, obj, closed, mu, kdf, kd, pm, mode,
                                              env, v2, vlim2, t, road)
            else:
                val = cur - base_local + local_term(p, k, d, i, obj, closed)
            if val < best - REL_TOL * abs(best):
                best = val
                best_o = on
        _place(p, r, nrm, i, best_o)
        _update_local(p, i, k, d, closed)
        if best_o != o0:
            o[i] = best_o
            cur = best
            moves += 1
    return cur, moves, trials


@njit(cache=True, inline="always")
def _seg(d, q, road):
    """Segment q's length along the road: the ground's d[q] on a flat road (road empty), else
    times the road's SEC (`kernels.road_lengths`)."""
    return d[q] if road.shape[0] == 0 else d[q] * road[RD_SEC, q]


@njit(cache=True, inline="always")
def _fwd(cur, lim, k, mu, d, q, kdf, kd, pm, vtop2, env, c0, wmax, road):
    """The forward step over segment q (`kernels.forward_step`, or `forward_step3` on a 3-D
    road with its load at vertex q)."""
    if road.shape[0] == 0:
        return forward_step(cur, lim, k[q], mu[q], d[q], G, kdf, kd, pm, vtop2, env, c0, wmax)
    return forward_step3(cur, lim, k[q], mu[q], d[q] * road[RD_SEC, q], road[RD_GN, q],
                         kdf + road[RD_KV, q], kd, pm, env, c0, wmax, road, q)


@njit(cache=True, inline="always")
def _bwd(cur, cap, k, mu, d, q, j, kdf, kd, env, road):
    """The backward step over segment q to vertex j (`kernels.backward_step`, or
    `backward_step3` on a 3-D road)."""
    if road.shape[0] == 0:
        return backward_step(cur, cap, k[j], mu[j], d[q], G, kdf, kd, env)
    return backward_step3(cur, cap, k[j], mu[j], d[q] * road[RD_SEC, q], road[RD_GN, j],
                          kdf + road[RD_KV, j], kd, env, road, j)


@njit(cache=True, inline="always")
def _vlim(k, mu, i, kdf, env, road):
    """Vertex i's cornering limit (`kernels.vertex_limit2`, or `vertex_limit3` on a 3-D
    road)."""
    if road.shape[0] == 0:
        return vertex_limit2(k[i], mu[i], G, kdf, env)
    return vertex_limit3(k[i], mu[i], road[RD_GN, i], kdf + road[RD_KV, i], env, road, i)


@njit(cache=True)
def _window(h, k, d, mu, kdf, kd, pm, vtop2, vlim2, f, gs, v, tseg, fw, gw, vw, tw, env, road):
    """Flying-lap time change after P_{h+1} moved (k, d, vlim2 already updated at h..h+2).

    The forward profile is recomputed from h until it meets the old one again past h+2, in
    speed and in the car's gearbox state gs (from there every input is unchanged, so it stays
    equal); the final profile from the end of that window downwards until it meets the old one
    below h; then the times of the segments in between. fw, gw, vw, tw receive the new values;
    returns (delta_s, flen, vlen), or flen = -1 when a change runs all the way round the loop
    (the caller then recomputes everything)."""
    n = k.shape[0]
    prev = h - 1 if h > 0 else n - 1
    gd, c0, wmax, wlow = get_state(gs, prev)
    cur = _fwd(f[prev], vlim2[h], k, mu, d, prev, kdf, kd, pm, vtop2, env,
               c0, wmax, road)
    gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, cur)
    fw[0] = cur
    put_state(gw, 0, gd, c0, wmax, wlow)
    flen = -1
    for s in range(1, n):
        q = h + s
        if q >= n:
            q -= n
        pq = q - 1 if q > 0 else n - 1
        cur = _fwd(cur, vlim2[q], k, mu, d, pq, kdf, kd, pm, vtop2, env,
                   c0, wmax, road)
        gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, cur)
        if s >= 3 and cur == f[q] and same_state(gs, q, gd, c0, wmax, wlow):
            flen = s
            break
        fw[s] = cur
        put_state(gw, s, gd, c0, wmax, wlow)
    if flen < 0:
        return 0.0, -1, 0
    e = h + flen - 1
    if e >= n:
        e -= n
    nx = e + 1 if e + 1 < n else 0
    cur = _bwd(v[nx], fw[flen - 1], k, mu, d, e, nx, kdf, kd, env, road)
    vw[0] = cur
    vlen = -1
    for u in range(1, n):
        q = e - u
        if q < 0:
            q += n
        nq = q + 1 if q + 1 < n else 0
        cap = fw[flen - 1 - u] if u < flen else f[q]
        cur = _bwd(cur, cap, k, mu, d, q, nq, kdf, kd, env, road)
        if u >= flen and cur == v[q]:
            vlen = u
            break
        vw[u] = cur
    if vlen < 0 or vlen + 1 > n:
        return 0.0, -1, 0
    lo = e - vlen + 1  # lowest changed index of v (may be negative: wraps)
    delta = 0.0
    q = lo - 1
    if q < 0:
        q += n
    vq = vw[e - q if e >= q else e - q + n] if _in(q, lo, vlen, n) else v[q]
    for w in range(vlen + 1):
        nq = q + 1 if q + 1 < n else 0
        vn = vw[e - nq if e >= nq else e - nq + n] if _in(nq, lo, vlen, n) else v[nq]
        tt = 2.0 * _seg(d, q, road) / (np.sqrt(vq) + np.sqrt(vn))
        tw[w] = tt
        delta += tt - tseg[q]
        q = nq
        vq = vn
    return delta, flen, vlen


@njit(cache=True, inline="always")
def _in(q, lo, length, n):
    """Is index q among the `length` indices lo, lo+1, ... (mod n)?"""
    off = q - lo
    if off < 0:
        off += n
    if off >= n:
        off -= n
    return off < length


@njit(cache=True)
def _commit(h, flen, vlen, f, gs, v, tseg, fw, gw, vw, tw):
    n = f.shape[0]
    for s in range(flen):
        f[(h + s) % n] = fw[s]
        copy_state(gs, (h + s) % n, gw, s)
    e = (h + flen - 1) % n
    for u in range(vlen):
        v[(e - u) % n] = vw[u]
    lo = e - vlen + 1
    for w in range(vlen + 1):
        tseg[(lo - 1 + w) % n] = tw[w]


@njit(cache=True)
def _refresh_vlim(i, k, mu, kdf, vlim2, env, road):
    n = k.shape[0]
    for q in (i - 1, i, i + 1):
        qq = q % n
        vlim2[qq] = _vlim(k, mu, qq, kdf, env, road)


@njit(cache=True, inline="always")
def _move_vertex(p, r, nrm, i, o, k, d, closed, mu, kdf, vlim2, env, road):
    """Put P_i at offset o and refresh what that changes: d, kappa and v_lim around it."""
    _place(p, r, nrm, i, o)
    _update_local(p, i, k, d, closed)
    _refresh_vlim(i, k, mu, kdf, vlim2, env, road)


@njit(cache=True)
def sweep_time_flying(r, nrm, lo, hi, o, step, mu, kdf, kd, pm, p, k, d, vlim2, f, gs, v,
                      tseg, total, env, road):
    """One pass of the linear algorithm on the flying-lap time, each trial evaluated
    incrementally (see _window); returns (time, moves, trials, full_recomputes)."""
    n = o.shape[0]
    vtop2 = model_top_speed2(kd, pm, env)
    fw = np.empty(n)
    gw = np.empty((4, n))
    vw = np.empty(n)
    tw = np.empty(n + 1)
    v2s = np.empty(n)
    gws = np.empty((4, n))
    fs = np.empty(n)
    ts = np.empty(n)
    gn, kn, cap2 = road_load(n, kdf, road)
    moves = trials = fulls = 0
    for i in range(n):
        h = i - 1 if i > 0 else n - 1
        o0 = o[i]
        best = total
        best_o = o0
        for sgn in (-1.0, 1.0):
            on = _trial_offset(o0, sgn, step, lo[i], hi[i])
            if on == o0:
                continue
            _move_vertex(p, r, nrm, i, on, k, d, True, mu, kdf, vlim2, env, road)
            trials += 1
            delta, flen, vlen = _window(h, k, d, mu, kdf, kd, pm, vtop2, vlim2, f, gs, v,
                                        tseg, fw, gw, vw, tw, env, road)
            if flen < 0:
                fulls += 1
                dr = road_lengths(d, road)
                speed_profile(k, dr, mu, gn, kn, cap2, kd, pm, 0, v2s, fs, ts, gws, env, road)
                val = segment_times(v2s, dr, 0, 0.0, ts)
            else:
                val = total + delta
            if val < best - REL_TOL * abs(best):
                best = val
                best_o = on
        _move_vertex(p, r, nrm, i, best_o, k, d, True, mu, kdf, vlim2, env, road)
        if best_o != o0:
            o[i] = best_o
            moves += 1
            delta, flen, vlen = _window(h, k, d, mu, kdf, kd, pm, vtop2, vlim2, f, gs, v,
                                        tseg, fw, gw, vw, tw, env, road)
            if flen < 0:
                dr = road_lengths(d, road)
                speed_profile(k, dr, mu, gn, kn, cap2, kd, pm, 0, v, vlim2, f, gs, env, road)
                total = segment_times(v, dr, 0, 0.0, tseg)
            else:
                _commit(h, flen, vlen, f, gs, v, tseg, fw, gw, vw, tw)
                total += delta
    return total, moves, trials, fulls


@njit(cache=True)
def profile_from_rest(k, d, mu, kdf, kd, pm, m, vlim2, f, gs, v, tseg, env, road):
    """The standing-start (m = n segments, position n is point 0 again) or open-stage
    (m = n - 1) profile on positions 0..m, as laptime.speed_profile computes it: forward f
    and its gearbox states gs, final v, segment times tseg; returns the time."""
    n = k.shape[0]
    vtop2 = model_top_speed2(kd, pm, env)
    for i in range(n):
        vlim2[i] = _vlim(k, mu, i, kdf, env, road)
    f[0] = 0.0
    gd, c0, wmax, wlow = start_state(env, 0.0)
    put_state(gs, 0, gd, c0, wmax, wlow)
    for q in range(m):
        j = q + 1 if q + 1 < n else 0
        f[q + 1] = _fwd(f[q], vlim2[j], k, mu, d, q, kdf, kd, pm, vtop2, env,
                        c0, wmax, road)
        gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, f[q + 1])
        put_state(gs, q + 1, gd, c0, wmax, wlow)
    v[m] = f[m]
    for q in range(m - 1, -1, -1):
        j = q + 1 if q + 1 < n else 0
        v[q] = _bwd(v[q + 1], f[q], k, mu, d, q, j, kdf, kd, env, road)
    total = 0.0
    for q in range(m):
        tseg[q] = 2.0 * _seg(d, q, road) / (np.sqrt(v[q]) + np.sqrt(v[q + 1]))
        total += tseg[q]
    return total


@njit(cache=True)
def _window_from_rest(h, m, k, d, mu, kdf, kd, pm, vtop2, vlim2, f, gs, v, tseg, fw, gw, vw,
                      tw, env, road):
    """_window for a lap from rest (positions 0..m, no wrap-around); needs 1 <= h and
    h + 2 <= m - 1 so that no changed vertex is position 0 or m. Returns (delta, flen, vlen)."""
    n = k.shape[0]
    gd, c0, wmax, wlow = get_state(gs, h - 1)
    cur = _fwd(f[h - 1], vlim2[h], k, mu, d, h - 1, kdf, kd, pm, vtop2, env,
               c0, wmax, road)
    gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, cur)
    fw[0] = cur
    put_state(gw, 0, gd, c0, wmax, wlow)
    flen = m - h + 1  # unless it merges, the change runs to the end
    for s in range(1, m - h + 1):
        q = h + s
        pq = q - 1
        cur = _fwd(cur, vlim2[q if q < n else 0], k, mu, d, pq, kdf, kd, pm, vtop2, env,
                   c0, wmax, road)
        gd, c0, wmax, wlow = forward_state(env, gd, c0, wmax, wlow, cur)
        if s >= 3 and cur == f[q] and same_state(gs, q, gd, c0, wmax, wlow):
            flen = s
            break
        fw[s] = cur
        put_state(gw, s, gd, c0, wmax, wlow)
    e = h + flen - 1
    if e == m:
        cur = fw[flen - 1]
    else:
        nx = e + 1 if e + 1 < n else 0
        cur = _bwd(v[e + 1], fw[flen - 1], k, mu, d, e, nx, kdf, kd, env, road)
    vw[0] = cur
    vlen = e + 1  # down to position 0 unless it merges
    for u in range(1, e + 1):
        q = e - u
        nq = q + 1 if q + 1 < n else 0
        cap = fw[flen - 1 - u] if u < flen else f[q]
        cur = _bwd(cur, cap, k, mu, d, q, nq, kdf, kd, env, road)
        if u >= flen and cur == v[q]:
            vlen = u
            break
        vw[u] = cur
    lo = e - vlen + 1
    first = lo - 1 if lo > 0 else 0
    last = e if e < m else m - 1
    delta = 0.0
    for q in range(first, last + 1):
        vq = vw[e - q] if q >= lo else v[q]
        vn = vw[e - q - 1] if q + 1 >= lo and q + 1 <= e else v[q + 1]
        tt = 2.0 * _seg(d, q, road) / (np.sqrt(vq) + np.sqrt(vn))
        tw[q - first] = tt
        delta += tt - tseg[q]
    return delta, flen, vlen


@njit(cache=True)
def sweep_time_from_rest(r, nrm, lo, hi, o, step, closed, mu, kdf, kd, pm, p, k, d, vlim2, f,
                         gs, v, tseg, total, env, road):
    """sweep_time_flying for a standing start (closed) or an open stage: trials near the
    ends, where a vertex is also position 0 or m, are evaluated in full."""
    n = o.shape[0]
    m = n if closed else n - 1
    vtop2 = model_top_speed2(kd, pm, env)
    fw = np.empty(m + 1)
    gw = np.empty((4, m + 1))
    vw = np.empty(m + 1)
    tw = np.empty(m + 1)
    vl = np.empty(n)
    fs = np.empty(m + 1)
    gss = np.empty((4, m + 1))
    vs = np.empty(m + 1)
    ts = np.empty(m)
    moves = trials = fulls = 0
    for i in range(n):
        h = i - 1
        local = h >= 1 and h + 2 <= m - 1
        o0 = o[i]
        best = total
        best_o = o0
        for sgn in (-1.0, 1.0):
            on = _trial_offset(o0, sgn, step, lo[i], hi[i])
            if on == o0:
                continue
            _move_vertex(p, r, nrm, i, on, k, d, closed, mu, kdf, vlim2, env, road)
            trials += 1
            if local:
                delta, flen, vlen = _window_from_rest(h, m, k, d, mu, kdf, kd, pm, vtop2,
                                                      vlim2, f, gs, v, tseg, fw, gw, vw, tw,
                                                      env, road)
                val = total + delta
            else:
                fulls += 1
                val = profile_from_rest(k, d, mu, kdf, kd, pm, m, vl, fs, gss, vs, ts, env, road)
            if val < best - REL_TOL * abs(best):
                best = val
                best_o = on
        _move_vertex(p, r, nrm, i, best_o, k, d, closed, mu, kdf, vlim2, env, road)
        if best_o != o0:
            o[i] = best_o
            moves += 1
            if local:
                delta, flen, vlen = _window_from_rest(h, m, k, d, mu, kdf, kd, pm, vtop2,
                                                      vlim2, f, gs, v, tseg, fw, gw, vw, tw,
                                                      env, road)
                for s in range(flen):
                    f[h + s] = fw[s]
                    copy_state(gs, h + s, gw, s)
                e = h + flen - 1
                for u in range(vlen):
                    v[e - u] = vw[u]
                first = e - vlen if e - vlen > 0 else 0
                last = e if e < m else m - 1
                for q in range(first, last + 1):
                    tseg[q] = tw[q - first]
                total += delta
            else:
                total = profile_from_rest(k, d, mu, kdf, kd, pm, m, vlim2, f, gs, v, tseg,
                                          env, road)
    return total, moves, trials, fulls


def expand(coarse: np.ndarray, index: np.ndarray, n: int, closed: bool) -> np.ndarray:
    """Offsets on the full vertex set from those on `index` (every other vertex): a removed
    vertex takes the mean of its neighbours' offsets (5.10)."""
    o = np.empty(n)
    o[index] = coarse
    missing = np.setdiff1d(np.arange(n), index)
    prev = missing - 1
    nxt = missing + 1
    if closed:
        nxt %= n
    else:  # an open line's removed last vertex has one neighbour only
        nxt = np.where(nxt < n, nxt, prev)
    o[missing] = (o[prev] + o[nxt]) / 2.0
    return o


def step_schedule(first: float, last: float) -> list[float]:
    """first, first/2, first/4, ... down to the last step not below `last`."""
    steps = [first]
    while steps[-1] / 2.0 >= last:
        steps.append(steps[-1] / 2.0)
    return steps


def run(problem, init: np.ndarray, *, step_m: float = 1.0, min_step_m: float = 0.001,
        fine_step_m: float | None = None, min_points: int = 30, levels: int | None = None,
        max_sweeps: int = 100_000, sweep_tol: float = 1e-7, incremental: bool = True,
        callback: ProgressCallback | None = None) -> MethodResult:
    """Linear algorithm from offsets `init`; returns offsets, objective value, evaluations
    (trials), iterations (sweeps), info levels, and status LIMIT where `max_sweeps` stopped it.

    The coarsest level starts at `step_m`; finer levels (starting from the interpolated coarse
    line) at `fine_step_m` (default step_m / 4). Should the levels end worse than `init`, the
    search is run again from `init` at full resolution, so the result is never worse. `levels`
    caps the number of simplifications (default: halve while at least `min_points` vertices
    remain; 0: full resolution only). `callback` gets a Progress after each sweep.
    A step ends when a sweep moves no vertex (the thesis's rule) or improves the objective by
    less than `sweep_tol` times its value.
    `incremental=False` evaluates every flying-lap trial with both full passes (for checks)."""
    if not (step_m > 0 and min_step_m > 0):
        raise InputError(f"step_m and min_step_m must be positive, got {step_m} and {min_step_m}")
    chain = [problem]
    idxs: list[np.ndarray] = []
    while (levels is None or len(idxs) < levels) and chain[-1].n // 2 >= min_points:
        coarse, idx = chain[-1].coarsen()
        chain.append(coarse)
        idxs.append(idx)
    starts = [problem.clip(init)]  # init restricted to each level
    for idx in idxs:
        starts.append(starts[-1][idx])
    fine_step = step_m / 4.0 if fine_step_m is None else fine_step_m
    sweeps = trials = 0
    o = starts[-1]
    for level in range(len(chain) - 1, -1, -1):
        prob = chain[level]
        if level < len(chain) - 1:
            o = prob.clip(expand(o, idxs[level], prob.n, prob.track.closed))
        lo, hi = prob.bounds
        r = prob.track.xy
        nrm = np.ascontiguousarray(prob.track.normals)
        ka = prob.kernel_args
        obj, closed, mode = ka.obj, ka.closed, ka.mode
        mu, kdf, kd, pm, env, road = ka.mu, ka.kdf, ka.kd, ka.pm, ka.env, ka.road
        n = prob.n
        k, d, v2, vlim2, t, f = (np.empty(n) for _ in range(6))
        gs = np.empty((4, n))
        gn, kn, cap2 = road_load(n, kdf, road)
        windowed = incremental and obj == TIME
        if windowed and mode != 0:  # positions 0..m of a lap from rest
            m = n if mode == 1 else n - 1
            f, v2, t = np.empty(m + 1), np.empty(m + 1), np.empty(m)
            gs = np.empty((4, m + 1))
        first = step_m if level == len(chain) - 1 else min(step_m, fine_step)
        for step in step_schedule(first, min_step_m):
            moves = 1
            gain = np.inf
            while moves and sweeps < max_sweeps and gain > sweep_tol:
                p = np.ascontiguousarray(prob.points(o))
                geometry(p, closed, k, d)
                if windowed and mode == 0:  # the incremental state, exact each sweep
                    dr = road_lengths(d, road)
                    speed_profile(k, dr, mu, gn, kn, cap2, kd, pm, 0, v2, vlim2, f, gs, env,
                                  road)
                    value = segment_times(v2, dr, 0, 0.0, t)
                    before = value
                    value, moves, tr, _ = sweep_time_flying(r, nrm, lo, hi, o, step, mu, kdf,
                                                            kd, pm, p, k, d, vlim2, f, gs, v2,
                                                            t, value, env, road)
                elif windowed:
                    value = profile_from_rest(k, d, mu, kdf, kd, pm, m, vlim2, f, gs, v2, t,
                                              env, road)
                    before = value
                    value, moves, tr, _ = sweep_time_from_rest(r, nrm, lo, hi, o, step, closed,
                                                               mu, kdf, kd, pm, p, k, d, vlim2,
                                                               f, gs, v2, t, value, env, road)
                else:
                    value = prob.evaluate(o)  # exact each sweep: the deltas never drift
                    before = value
                    value, moves, tr = sweep(r, nrm, lo, hi, o, step, obj, closed, mu, kdf, kd,
                                             pm, mode, p, k, d, v2, vlim2, t, value, env, road)
                gain = (before - value) / abs(before) if before != 0 else 0.0
                sweeps += 1
                trials += tr
                if callback is not None:
                    callback(Progress("linear", f"{problem.objective}, level "
                                      f"{len(chain) - level}/{len(chain)}, step {step:.3g} m, "
                                      f"{moves} moves", value))
    value = problem.evaluate(o)
    if len(chain) > 1 and problem.evaluate(starts[0]) < value:
        # the coarse levels led somewhere worse than the start: search from the start instead
        alt = run(problem, starts[0], step_m=step_m, min_step_m=min_step_m, levels=0,
                  max_sweeps=max(0, max_sweeps - sweeps), sweep_tol=sweep_tol,
                  incremental=incremental, callback=callback)
        ended = (f"stopped at max_sweeps={max_sweeps}" if alt.status == LIMIT
                 else f"{alt.iterations + sweeps} sweeps")
        return alt.replace(evaluations=alt.evaluations + trials,
                           iterations=alt.iterations + sweeps,
                           message=f"{ended}; the {len(chain)} levels ended worse than the "
                           f"start: searched again from it at full resolution",
                           info={"levels": len(chain)})
    if sweeps >= max_sweeps:
        return MethodResult(o, value, trials, sweeps, LIMIT,
                            f"stopped at max_sweeps={max_sweeps}", info={"levels": len(chain)})
    return MethodResult(o, value, trials, sweeps,
                        message=f"{sweeps} sweeps on {len(chain)} level"
                        f"{'s' if len(chain) > 1 else ''}, down to a step of {step:.3g} m",
                        info={"levels": len(chain)})
