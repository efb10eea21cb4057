"""The thesis's linear algorithm (5.4.1) with its resolution scheme (5.10).

A coordinate search: each vertex in turn tries its offset one step left and one step right
(clamped to the bounds 5.3) and keeps the better if it beats the current line; sweeps repeat
until none moves, then the step halves, down to a minimum step. The resolution scheme first
solves a track with every other vertex removed (recursively), then puts the removed vertices
back at the mean of their neighbours' offsets (5.10) and goes on at full resolution.

Speed: a move of P_i changes only d_{i-1}, d_i and kappa_{i-1..i+1}, so each trial updates
those five numbers in place (no full geometry pass); the local objectives (length, curvature,
angles) then change by the difference of those terms alone, O(1) per trial, while the time
objective reruns the speed profile (both passes), the only part that is truly global.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..laptime import geometry, kappa, segment
from ..objectives import TIME, local_term, objective_from_geometry

#: a trial must improve the objective by more than this fraction to count as a move, so that
#: rounding noise can never make the search cycle
REL_TOL = 1e-12


@njit(cache=True, inline="always")
def _place(p, r, nrm, i, o):
    p[i, 0] = r[i, 0] + o * nrm[i, 0]
    p[i, 1] = r[i, 1] + o * nrm[i, 1]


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
          cur):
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
            on = o0 + sgn * step
            if on < lo[i]:
                on = lo[i]
            elif on > hi[i]:
                on = hi[i]
            if on == o0:
                continue
            _place(p, r, nrm, i, on)
            _update_local(p, i, k, d, closed)
            trials += 1
            if obj == TIME:
                val = objective_from_geometry(p, k, d, obj, closed, mu, kdf, kd, pm, mode,
                                              v2, vlim2, t)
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
    else:
        nxt = np.minimum(nxt, n - 1)
    o[missing] = (o[prev] + o[nxt]) / 2.0
    return o


def step_schedule(first: float, last: float) -> list[float]:
    """first, first/2, first/4, ... down to the last step not below `last`."""
    steps = [first]
    while steps[-1] / 2.0 >= last:
        steps.append(steps[-1] / 2.0)
    return steps


def run(problem, init: np.ndarray, *, step_m: float = 1.0, min_step_m: float = 0.02,
        fine_step_m: float | None = None, min_points: int = 30, levels: int | None = None,
        max_sweeps: int = 100_000, callback=None) -> dict:
    """Linear algorithm from offsets `init`; returns offsets, objective value and counters.

    The coarsest level starts at `step_m`; finer levels (starting from the interpolated coarse
    line, or from `init` where that is better) at `fine_step_m` (default step_m / 4). `levels`
    caps the number of simplifications (default: halve while at least `min_points` vertices
    remain; 0: full resolution only). `callback(info)` is called after each sweep with a dict
    (level, levels, step_m, value, moves, n). The result is never worse than `init`."""
    if not (step_m > 0 and min_step_m > 0):
        raise ValueError("step_m and min_step_m must be positive")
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
            if prob.evaluate(starts[level]) < prob.evaluate(o):
                o = starts[level].copy()
        lo, hi = prob.bounds
        r = prob.track.xy
        nrm = np.ascontiguousarray(prob.track.normals)
        obj, closed, mu, kdf, kd, pm, mode = prob.kernel_args
        n = prob.n
        k, d, v2, vlim2, t = (np.empty(n) for _ in range(5))
        first = step_m if level == len(chain) - 1 else min(step_m, fine_step)
        for step in step_schedule(first, min_step_m):
            moves = 1
            while moves and sweeps < max_sweeps:
                p = np.ascontiguousarray(prob.points(o))
                geometry(p, closed, k, d)
                value = prob.evaluate(o)  # exact each sweep: the deltas never drift
                value, moves, tr = sweep(r, nrm, lo, hi, o, step, obj, closed, mu, kdf, kd, pm,
                                         mode, p, k, d, v2, vlim2, t, value)
                sweeps += 1
                trials += tr
                if callback is not None:
                    callback({"level": level, "levels": len(chain), "step_m": step,
                              "value": value, "moves": moves, "n": n})
    return {"offsets": o, "value": problem.evaluate(o), "sweeps": sweeps, "evaluations": trials,
            "levels": len(chain)}
