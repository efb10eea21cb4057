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
  conditioned at 5 m spacing: most iterations go into moving long stretches of line together.
  As in the thesis's resolution scheme (5.10), the line is first optimized on every 2^L-th
  vertex (down to about 50-100 vertices), then each finer level starts from the coarser line
  (removed vertices take their neighbours' mean offset).
- **A compiled quasi-Newton solver.** Each stage is a projected L-BFGS (`gradient.
  minimize_time`, numba): scipy's L-BFGS-B spends about as long per iteration in its Python
  wrapper as the gradient itself takes (0.4 ms against 0.3 ms on Spa), and the 1 s target
  needs several thousand iterations. A long memory (40 pairs) pays: against 10 it took the gap
  to the NLP reference from 0.11 % to 0.07 % on Austin/road.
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

from ..errors import InputError
from .gradient import TimeMinimizer
from .linear import expand
from .problem import LineProblem
from .result import MethodResult

#: (eps, iterations) per stage on the coarse levels and on the full-resolution level
COARSE_SCHEDULE: tuple[tuple[float, int], ...] = ((0.3, 400), (0.1, 400))
FINE_SCHEDULE: tuple[tuple[float, int], ...] = ((0.1, 500), (0.03, 500), (0.01, 300), (0.0, 300))
#: the full level's iterations are for this many vertices (Spa, the largest shared track); a
#: smaller track gets proportionally more (at most twice as many) in about the same time
BUDGET_VERTICES = 1400
#: c of the preconditioner M = I + c D2^T D2 (D2: second differences of the offsets)
PRECONDITION = 10.0


def _schedule(value: Sequence, what: str) -> tuple[tuple[float, int], ...]:
    try:
        out = tuple((float(e), int(i)) for e, i in value)
    except (TypeError, ValueError) as err:
        raise InputError(f"mintime: {what} must be (eps, iterations) pairs") from err
    if not out or any(e < 0 or i < 0 for e, i in out):
        raise InputError(f"mintime: {what} needs at least one stage, eps >= 0, iterations >= 0")
    return out


def run(problem: LineProblem, init: np.ndarray | None = None, *, levels: int | None = None,
        min_points: int = 50, memory: int = 40, precondition: float = PRECONDITION,
        schedule: Sequence[tuple[float, int]] = FINE_SCHEDULE,
        coarse_schedule: Sequence[tuple[float, int]] = COARSE_SCHEDULE,
        callback: Callable[[dict], Any] | None = None) -> MethodResult:
    """Minimise the lap time of `problem` (objective 'time', any mode).

    Without `init`: from the centre line on the coarsest level (halving while more than
    2 * min_points vertices remain, at most `levels` times), each level's stages
    (`coarse_schedule`, then `schedule` on the full level, its iterations scaled by
    BUDGET_VERTICES / n between 1 and 2), preconditioned with c = `precondition` (0: none). With
    `init` (offsets): the
    full-level stages from it. Returns offsets, value (the estimate of that line), iterations,
    evaluations and levels; never worse than the start. `callback(info)` after each stage."""
    if problem.objective != "time":
        raise InputError(f"method 'mintime' minimises lap time, not '{problem.objective}'")
    if min_points < 3 or memory < 1 or not precondition >= 0.0:
        raise InputError("mintime: min_points must be >= 3, memory >= 1 and precondition >= 0")
    fine = _schedule(schedule, "schedule")
    coarse_stages = _schedule(coarse_schedule, "coarse_schedule")
    chain = [problem]
    idxs: list[np.ndarray] = []
    if init is None:
        while (levels is None or len(idxs) < levels) and chain[-1].n > 2 * min_points:
            coarse, idx = chain[-1].coarsen()
            chain.append(coarse)
            idxs.append(idx)
        start = problem.track.centerline_offsets(problem.vehicle.width_m)
    else:
        start = np.asarray(init, dtype=np.float64)
    start = problem.clip(start)
    o = start
    for idx in idxs:
        o = o[idx]
    iterations = evaluations = 0
    for level in range(len(chain) - 1, -1, -1):
        prob = chain[level]
        if level < len(chain) - 1:
            o = prob.clip(expand(o, idxs[level], prob.n, prob.track.closed))
        solver = TimeMinimizer(prob, memory, precondition)
        scale = min(2.0, max(1.0, BUDGET_VERTICES / prob.n)) if level == 0 else 1.0
        for eps, iters in (fine if level == 0 else coarse_stages):
            o, value = solver(o, eps, round(iters * scale))
            if callback is not None:
                callback({"level": level, "levels": len(chain), "eps": eps, "value": value,
                          "n": prob.n})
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
                        info={"levels": len(chain)})
