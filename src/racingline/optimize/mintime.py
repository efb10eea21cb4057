"""Minimum lap time: exact gradients of the estimate, smoothing continuation, coarse-to-fine.

The objective is the project's lap-time estimate itself (laptime.py), as a function of the
offsets, for any lap mode (flying, standing, open). What it does and why:

- **Exact gradients.** `gradient.time_and_gradient` differentiates the forward and backward
  passes in reverse mode: one value-and-gradient costs a few lap-time evaluations, whatever the
  number of offsets (finite differences would cost n evaluations).
- **Smoothing continuation.** The estimate is only piecewise smooth: every pass takes a min, so
  the lap time is locally the largest of smooth branches, and gradient methods stall where
  branches cross, which is exactly where fast lines lie (an apex whose curvature is spread over
  several vertices, a braking point that meets a corner's limit). Measured on Budapest with
  the road car, L-BFGS on the estimate itself stalls 10 % above the optimum from the centre
  line. So the passes' mins are first replaced by soft minima of width eps (a fraction of the
  speed^2 a segment can gain at full grip), and eps is lowered stage by stage to 0, the
  estimate itself; each stage starts from the last one's line.
- **Coarse to fine.** Curvature is a second difference of the offsets, so the problem is badly
  conditioned at 5 m spacing: most iterations go into moving long stretches of line together. As
  in the thesis's resolution scheme (5.10), the line is first optimized on every 2^L-th vertex
  (down to about 50-100 vertices), then each finer level starts from the coarser line
  (`prolong`): a cubic spline through the coarse line's points, cut by each fine vertex's
  normal, moved inside the fine bounds by smooth dents. Giving a removed vertex its neighbours'
  mean offset, as the thesis does, doubles the curvature of the offsets at the kept vertices and
  zeroes it between them, and a clip at the finer bounds leaves kinks (Austin's turn 1 at 2 m:
  the prolonged line 0.43 m over them): on Spa resampled at 2 m with the formula car the full
  level started 37 s slower than its coarse line (139.3 s against 101.6 s) and kept a zigzag at
  La Source (curvature +0.60 then -0.65 1/m where the inside line passes 1 m from where the
  normals meet, 0.4-0.6 m between points): 103.895 s against 101.606 s at the native 5 m. Every
  level at most FINE_SPACING_M apart (the shared tracks' full level only) runs the full stages,
  so a finer resampling first converges at about the native spacing; with both, 2 m and 3 m
  resamplings of the 13 x 3 shared cases are within +0.05 % of their native lap times or faster
  (bench/bench_spacing.py; Spa / formula 101.434 s at 2 m).
- **A compiled quasi-Newton solver.** Each stage is a projected L-BFGS (`gradient.
  minimize_time`, numba): scipy's L-BFGS-B spends about as long per iteration in its Python
  wrapper as the gradient itself takes (0.4 ms against 0.3 ms on Spa), and the 1 s target
  needs several thousand iterations. A long memory (40 pairs) pays: against 10 it took the gap
  to the NLP reference from 0.11 % to 0.07 % on Austin/road. The memory is kept from one
  stage of a level to the next, and a rejected step is cut to the minimum of the quadratic
  through its end rather than halved. Under the car model on the 13 x 3 shared cases (its
  old schedule), the kept memory made 31 lines faster (by up to 0.045 %) and 2 slower (by at
  most 0.003 %), and took the slowest run from 1.23 s to 1.02 s (Monza/road); the cut took
  Monza/road from 5455 evaluations to 4658. Under the point mass both made 35 of the 39
  lines faster (by up to 0.012 %) and one 3 ms slower, in about the same time.
- **A curvature preconditioner.** L-BFGS's starting Hessian is gamma M, M = I + c D2^T D2
  (D2 the second difference of the offsets, c = `precondition`), rather than gamma I: a step is
  the gradient smoothed along the line, as the lap time's Hessian is mostly that of the
  curvature. It costs two banded (pentadiagonal Cholesky) solves per iteration. Measured on
  the 13 x 3 shared cases (same iterations): c = 10 took the worst gap to the NLP reference
  from +0.28 % to +0.08 % and the cases slower than it from 27 to 13; c = 3 and 30 were a
  little worse, 100 and more much worse.

Measured (bench/bench_methods.py --all --nlp, 13 tracks x 3 cars): within 0.1 % of the IPOPT
direct-transcription reference (`nlp`, which starts from this line) or better in every case,
and below every other method, in at most 0.81 s a track.
The result is never slower than the start line (the centre line, or `init`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError
from .gradient import TimeMinimizer
from .problem import LineProblem
from .result import MethodResult

#: (eps, iterations) per stage on the coarse levels and on the full-resolution level
COARSE_SCHEDULE: tuple[tuple[float, int], ...] = ((0.3, 400), (0.1, 400))
FINE_SCHEDULE: tuple[tuple[float, int], ...] = ((0.1, 500), (0.03, 500), (0.01, 300), (0.0, 300))
#: the car model's (its default): one coarse stage, not two, a short first stage on the full
#: level and a stage at 0.003 before the estimate itself. Its tables' interpolation is only
#: piecewise linear: at eps = 0.3 the smoothed engine-or-tyre minimum lies so far below both
#: (the lap 15 % slow, against the point mass's 6 %) that the stage optimizes a line for the
#: smoothing. On the full level the coarse line is already settled at eps = 0.1 (IMS/gt:
#: 870 iterations gained 0.04 %) and the car's lines still gain at eps <= 0.01, so those
#: iterations went there (with the L-BFGS memory kept from stage to stage): on the 13 x 3
#: shared cases the worst gap to the NLP reference went from +0.124 % to +0.088 % (IMS/gt),
#: the slowest run from 1.22 s (Monza/road) to 0.89 s (Austin/road; bench/bench_mintime.py)
CAR_COARSE_SCHEDULE: tuple[tuple[float, int], ...] = ((0.1, 400),)
CAR_FINE_SCHEDULE: tuple[tuple[float, int], ...] = ((0.1, 150), (0.03, 500), (0.01, 500),
                                                    (0.003, 300), (0.0, 300))
#: the full level's iterations are for this many vertices (Spa, the largest shared track); a
#: smaller track gets proportionally more (at most twice as many) in about the same time
BUDGET_VERTICES = 1400
#: under the car model a 3-D road's value and gradient costs about 1.5 flat ones (its tyre
#: tables read between two load layers; Mount Panorama's at 5 m: 0.250 against 0.164 ms at
#: eps 0, 0.396 against 0.28 ms at 0.03), so its full level gets 1 / 1.5 of the iterations,
#: in about the same time: there, 2 / 3 of them cost +0.003 % of lap time
CAR_ROAD3_COST = 1.5
#: c of the preconditioner M = I + c D2^T D2 (D2: second differences of the offsets); the
#: car model's is stiffer (with its schedule, 20 against 10 took IMS/gt from +0.096 % to
#: +0.077 % of the NLP and the mean gap of the 39 cases from 0.023 % to 0.022 %)
PRECONDITION = 10.0
CAR_PRECONDITION = 20.0
#: levels whose vertices are at most this far apart (m, on average) run the full-level stages;
#: the shared tracks' 5 m full level is the only one, a 2 m resampling's 2 m and 4 m levels both
FINE_SPACING_M = 7.0
#: the most curvature (1/m) a dent of `prolong` adds to the line where it leaves the bounds
DENT_CURVATURE = 1e-3


def _schedule(value: Sequence, what: str) -> tuple[tuple[float, int], ...]:
    try:
        out = tuple((float(e), int(i)) for e, i in value)
    except (TypeError, ValueError) as err:
        raise InputError(f"mintime: {what} must be (eps, iterations) pairs") from err
    if not out or any(e < 0 or i < 0 for e, i in out):
        raise InputError(f"mintime: {what} needs at least one stage, eps >= 0, iterations >= 0")
    return out


def prolong(coarse: LineProblem, offsets: np.ndarray, fine: LineProblem,
            index: np.ndarray) -> np.ndarray:
    """The line with `offsets` on `coarse` (fine's vertices `index`) as offsets on `fine`:
    where each fine vertex's normal crosses a cubic spline through the coarse line's points
    (by chord length, periodic on a loop), then inside fine's bounds (`_dent_inside`). A
    vertex whose normal the spline does not cross nearby takes the offset interpolated
    between its coarse neighbours'."""
    q = coarse.points(offsets)
    track = fine.track
    closed = track.closed
    n = fine.n
    pts = np.vstack([q, q[:1]]) if closed else q
    seg = np.hypot(*np.diff(pts, axis=0).T)
    seg = np.maximum(seg, 1e-9 * max(float(seg.sum()), 1.0))  # coincident points: a tiny step
    u = np.concatenate([[0.0], np.cumsum(seg)])
    spline = CubicSpline(u, pts, bc_type="periodic" if closed else "not-a-knot")
    # first guess: each vertex's share of its coarse interval, by vertex count
    vertex = np.arange(n)
    j = np.searchsorted(index, vertex, side="right") - 1
    nxt = np.append(index[1:], n if closed else index[-1])
    span = np.maximum(nxt[j] - index[j], 1)
    x = u[j] + seg[np.minimum(j, len(seg) - 1)] * (vertex - index[j]) / span
    r, nrm, tng = track.xy, track.normals, track.tangents
    limit = np.max(seg)
    for _ in range(8):  # Newton on (S(x) - R_i) . t_i = 0: the crossing of the normal
        gap = np.einsum("ij,ij->i", spline(x) - r, tng)
        slope = np.einsum("ij,ij->i", spline(x, 1), tng)
        step = np.where(slope > 1e-6, gap / np.where(slope > 1e-6, slope, 1.0), 0.0)
        x = x - np.clip(step, -limit, limit)
        if not closed:  # an end vertex's normal may cross the end piece's continuation
            x = np.clip(x, -limit, u[-1] + limit)
    p = spline(x)
    out = np.einsum("ij,ij->i", p - r, nrm)
    off = ~(np.abs(np.einsum("ij,ij->i", p - r, tng)) < 1e-6) | ~np.isfinite(out)
    if off.any():
        near = np.interp(vertex, index, offsets, period=n if closed else None)
        out[off] = near[off]
    return _dent_inside(fine, out)


def _dent_inside(problem: LineProblem, o: np.ndarray) -> np.ndarray:
    """Offsets o moved inside the bounds by smooth dents instead of a clip: where o is over a
    bound by a, the line moves in by a over +-2 vertices, then by a cos^2 shoulder of half
    width W = pi sqrt(a / (2 DENT_CURVATURE)) (at least 3 vertices), which adds at most
    DENT_CURVATURE to its curvature; the largest dent wins, a moving mean over 5 vertices
    smooths the joins, and what is still over a bound (a narrow track) is clipped. A clipped
    vertex would leave a kink, which at 2 m spacing costs a hairpin several m/s and the
    optimizer a thousand iterations to undo."""
    lo, hi = problem.bounds
    track = problem.track
    n = problem.n
    length = track.length_m
    h = length / n
    s = track.s_m
    if track.closed:  # three laps of stations, so that a dent's window may wrap
        s3 = np.concatenate([s - length, s, s + length])
        i3 = np.tile(np.arange(n), 3)
    else:
        s3, i3 = s, np.arange(n)
    out = np.asarray(o, dtype=np.float64).copy()
    for sign, excess in ((1.0, out - hi), (-1.0, lo - out)):
        over = np.flatnonzero(excess > 0.0)
        if not len(over):
            continue
        dent = np.zeros(n)
        flat = 2.0 * h
        for v in over:
            a = excess[v]
            shoulder = max(3.0 * h, np.pi * np.sqrt(a / (2.0 * DENT_CURVATURE)))
            reach = min(flat + shoulder, 0.5 * length) if track.closed else flat + shoulder
            a0 = np.searchsorted(s3, s[v] - reach, side="left")
            a1 = np.searchsorted(s3, s[v] + reach, side="right")
            win = i3[a0:a1]
            dist = np.abs(s3[a0:a1] - s[v])
            t = np.clip((dist - flat) / shoulder, 0.0, 1.0)
            dent[win] = np.maximum(dent[win], a * np.cos(0.5 * np.pi * t) ** 2)
        k = 2
        padded = (np.concatenate([dent[-k:], dent, dent[:k]]) if track.closed
                  else np.pad(dent, k, mode="edge"))
        smooth = np.convolve(padded, np.full(2 * k + 1, 1.0 / (2 * k + 1)), "valid")
        out -= sign * np.maximum(smooth, np.maximum(excess, 0.0))
    return problem.clip(out)


def run(problem: LineProblem, init: np.ndarray | None = None, *, levels: int | None = None,
        min_points: int = 50, memory: int = 40, precondition: float | None = None,
        schedule: Sequence[tuple[float, int]] | None = None,
        coarse_schedule: Sequence[tuple[float, int]] | None = None,
        callback: Callable[[dict], Any] | None = None) -> MethodResult:
    """Minimise the lap time of `problem` (objective 'time', any mode).

    Without `init`: from the centre line on the coarsest level (halving while more than
    2 * min_points vertices remain, at most `levels` times), each level's stages
    (`coarse_schedule`, then `schedule` on the full level and on every level at most
    FINE_SPACING_M apart, its iterations scaled by BUDGET_VERTICES / n between 1 and 2, under
    the car model on a 3-D road divided by CAR_ROAD3_COST; None: the model's, FINE_SCHEDULE
    and COARSE_SCHEDULE or the car's CAR_*), each finer level from the coarser line by
    `prolong`, preconditioned with c = `precondition` (0: none; None: PRECONDITION, the car's
    CAR_PRECONDITION), one L-BFGS memory per level.
    With `init` (offsets): the full-level stages from it. Returns offsets, value (the
    estimate of that line), iterations, evaluations and levels; never worse than the start;
    info['smoothed']: (eps, offsets) of the full level's last stage with eps > 0 (the optimum
    of the smoothed estimate, where `racingline.sensitivity` differentiates).
    `callback(info)` after each stage."""
    if problem.objective != "time":
        raise InputError(f"method 'mintime' minimises lap time, not '{problem.objective}'")
    car = problem.model == "car"
    if precondition is None:
        precondition = CAR_PRECONDITION if car else PRECONDITION
    if min_points < 3 or memory < 1 or not precondition >= 0.0:
        raise InputError("mintime: min_points must be >= 3, memory >= 1 and precondition >= 0")
    fine = _schedule((CAR_FINE_SCHEDULE if car else FINE_SCHEDULE) if schedule is None
                     else schedule, "schedule")
    coarse_stages = _schedule((CAR_COARSE_SCHEDULE if car else COARSE_SCHEDULE)
                              if coarse_schedule is None else coarse_schedule, "coarse_schedule")
    cost = CAR_ROAD3_COST if car and problem.kernel_args.road.shape[0] > 0 else 1.0
    chain = [problem]
    idxs: list[np.ndarray] = []
    if init is None:
        while (levels is None or len(idxs) < levels) and chain[-1].n > 2 * min_points:
            coarse, idx = chain[-1].coarsen()
            chain.append(coarse)
            idxs.append(idx)
        start = problem.centre_offsets()
    else:
        start = np.asarray(init, dtype=np.float64)
    start = problem.clip(start)
    o = start
    for idx in idxs:
        o = o[idx]
    iterations = evaluations = 0
    smoothed = None  # the full level's line after its last stage with eps > 0
    for level in range(len(chain) - 1, -1, -1):
        prob = chain[level]
        if level < len(chain) - 1:
            o = prolong(chain[level + 1], o, prob, idxs[level])
        solver = TimeMinimizer(prob, memory, precondition)
        full = level == 0 or prob.track.length_m / prob.n <= FINE_SPACING_M
        scale = min(2.0, max(1.0, BUDGET_VERTICES / prob.n)) / cost if full else 1.0
        for eps, iters in (fine if full else coarse_stages):
            o, value = solver(o, eps, round(iters * scale))
            if level == 0 and eps > 0.0:
                smoothed = (eps, o.copy())
            if callback is not None:
                callback({"level": level, "levels": len(chain), "eps": eps, "value": value,
                          "n": prob.n, "stages": (len(chain) - 1) * len(coarse_stages)
                          + len(fine)})
        iterations += solver.iterations
        evaluations += solver.evaluations
    o = problem.clip(o)
    value = problem.evaluate(o)
    start_value = problem.evaluate(start)
    if start_value < value:
        o, value = start, start_value
    return MethodResult(o, value, evaluations, iterations,
                        message=f"{len(chain)} level{'s' if len(chain) > 1 else ''}"
                        + ("; no stage beat the start line: returned it" if o is start else ""),
                        info={"levels": len(chain),
                              **({"smoothed": smoothed} if smoothed is not None else {})})
