"""Minimum-curvature and shortest-path lines as quadratic programmes on the offsets.

Both methods keep the thesis's decision (one offset o_i per track vertex along its unit normal
N_i, so the line's points are P_i = R_i + o_i N_i, linear in o) and its bounds lo <= o <= hi
(5.3); pinned vertices (``problem.pins``, a sequence of (vertex, offset) pairs) become equality
rows lo_i = hi_i = offset. What differs from the linear algorithm is that the objective is a
convex quadratic in o, solved exactly (to the solver's tolerance) in one go.

Minimum curvature (`run_mincurv`), after Heilmeier et al. 2019, "Minimum curvature trajectory
planning and control for an autonomous race car" (Vehicle System Dynamics 58(10)), and TUM's
``opt_min_curv`` in global_racetrajectory_optimization. Heilmeier writes the curvature of a
spline through the line points with the first derivatives frozen at the reference line, so
that it is linear in the offsets. Here the same idea on the polyline itself: around a
reference line Q (its segment lengths d_i = |Q_{i+1} - Q_i| and unit normals n_i, from the
tangent (a + b) / 2 as in the track model) the curvature at vertex i is taken as

    kappa_i(o) ~= 2 / (d_{i-1} + d_i) * n_i . [(P_{i+1} - P_i) / d_i - (P_i - P_{i-1}) / d_{i-1}]

the non-uniform second difference of the line along its arc length, projected on the normal.
It is linear in o (one tridiagonal row per vertex, plus a constant), and exact for points
evenly spaced on a circle. The QP is

    minimise  sum_i kappa_i(o)^2    subject to  lo <= o <= hi  (and the pins),

summed over every vertex of a loop (indices wrap) or over the interior vertices of an open
line (1 .. n-2, as the "curvature" objective counts them; the two end offsets are free within
their bounds and enter only through their neighbours' rows). The first reference is the start
line (`init`, by default the centre line, Heilmeier's reference). The linearisation is off
where the line moves far from its reference (segments shorten on the inside of a corner), so
``iterations=N > 1`` re-linearises around the previous solution's line (TUM's iterative mode);
each QP is still in the offsets of the ORIGINAL track vertices along the ORIGINAL normals, so
the bounds stay exact. Two re-linearisations: ``relinearise="model"`` is TUM's (the same
second-difference model about the new line); ``relinearise="exact"`` (the default) linearises
the exact discrete curvature (the circle through three points, 5.7, that the "curvature"
objective sums), a Gauss-Newton step on sum kappa^2 with the step halved until the exact
sum decreases. The model's fixed point is not a minimiser of the exact sum (it ignores how
d_i and n_i move with o); Gauss-Newton's is a KKT point of it: on Spa (1401 points) three
iterations give 0.0859 1/m^2 exact vs 0.0923 for the model form and 0.0857 for the linear
algorithm. The lowest-sum iterate is returned (``best_iteration``; with "exact" that is the last).
The objective is scaled by s^2 (s the median reference segment length: rows in metres) for the
solver's sake.

Shortest path (`run_shortest`), TUM's ``opt_shortest_path``: minimise sum_i w_i |P_{i+1} - P_i|^2
over the segments (the closing one on a loop), exactly quadratic in o since P is linear in o.
With ``iterations=1`` (the default, TUM's form) all w_i = 1: the sum of squared segment lengths,
the standard convex proxy for length. With ``iterations=N > 1`` the further solves re-weight by
w_i = 1 / |P_{i+1} - P_i| of the previous line: since |e| <= |e|^2 / (2 |e0|) + |e0| / 2, each
weighted solve minimises an upper bound of the true length that touches it at the previous
line (majorise-minimise, i.e. iteratively re-weighted least squares), so the true length never
increases from one iteration to the next and approaches the true shortest path.

Why OSQP: a well-kept, widely used open-source convex QP solver (operator splitting with a
sparse LDL^T factorisation; Stellato et al. 2020) that takes scipy sparse matrices directly.
Both problems are sparse (banded Hessian, bound rows only); TUM's code uses quadprog (dense,
O(n^3) on 1400 vertices). The curvature Hessian is a fourth-difference operator, badly
conditioned, on which ADMM needs tens of thousands of iterations for 1e-6 (1.3 s on Spa), and
its own polish often fails at looser tolerances. So: OSQP at eps_abs = eps_rel = 1e-4
(polish on, verbose off); any status but "solved" raises `QPSolveError`. Its answer is then
made exact by primal-dual active-set steps (Hintermueller, Ito & Kunisch 2002) started from
OSQP's primal and dual: fix the bound-active offsets, solve the rest from the sparse KKT
system, repeat until the active set repeats, and accept only if the KKT conditions hold (free
gradient below 1e-7, bound multipliers of the right sign). Should that not settle, OSQP goes on
(warm) at eps / 10, down to 1e-6, whose answer is then kept as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import InputError
from ..kernels import geometry
from .result import LIMIT, SUCCESS, MethodResult, Progress, ProgressCallback

#: OSQP settings used for every solve (see the module docstring)
OSQP_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-4,
    "eps_rel": 1e-4,
    "max_iter": 200_000,
    "polishing": True,
    "verbose": False,
}

#: the tightest OSQP tolerance tried when the refinement does not settle
EPS_FLOOR = 1e-6

#: KKT tolerance of the refined solution (gradient entries, scaled objective)
KKT_TOL = 1e-7


#: how many solves ended with OSQP's answer alone (the refinement did not settle)
SOLVE_STATS = {"unrefined": 0}


class QPSolveError(RuntimeError):
    """OSQP did not report the quadratic programme as solved."""


def pinned_bounds(problem, lo: np.ndarray | None = None,
                  hi: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray]:
    """The problem's bounds with its pins (``problem.pins``: (vertex, offset) pairs) as
    equality bounds: returns (lo, hi, pin indices, pin offsets). A pin off the track or on a
    vertex that does not exist is an InputError."""
    if lo is None or hi is None:
        lo, hi = problem.bounds
    lo = np.array(lo, dtype=np.float64)
    hi = np.array(hi, dtype=np.float64)
    n = len(lo)
    pins = list(getattr(problem, "pins", ()) or ())
    idx = np.array([int(i) for i, _ in pins], dtype=np.int64)
    val = np.array([float(v) for _, v in pins], dtype=np.float64)
    for i, v in zip(idx, val, strict=True):
        if not 0 <= i < n:
            raise InputError(f"pin at vertex {i}: the track has vertices 0..{n - 1}")
        if not (lo[i] - 1e-9 <= v <= hi[i] + 1e-9):
            raise InputError(f"pin at vertex {i}: offset {v:.3f} m is outside the bounds "
                             f"[{lo[i]:.3f}, {hi[i]:.3f}] m")
        lo[i] = hi[i] = v
    return lo, hi, idx, val


def finish_offsets(o: np.ndarray, lo: np.ndarray, hi: np.ndarray, pin_idx: np.ndarray,
                   pin_val: np.ndarray) -> np.ndarray:
    """Clip a solver's answer onto the bounds (it may stray by the tolerance) and set the pins
    exactly."""
    o = np.clip(np.asarray(o, dtype=np.float64), lo, hi)
    o[pin_idx] = pin_val
    return o


def _kkt_ok(hess: sp.csr_matrix, grad: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            x: np.ndarray) -> bool:
    """Do x's KKT conditions hold: inside the box, zero gradient where free, gradient pointing
    out of the box where at a bound?"""
    if (x < lo - 1e-9).any() or (x > hi + 1e-9).any():
        return False
    g = hess @ x + grad
    tol = KKT_TOL * max(1.0, float(np.abs(grad).max()))
    at_lo = x <= lo + 1e-12
    at_hi = x >= hi - 1e-12
    free = ~(at_lo | at_hi)
    return bool((np.abs(g[free]) <= tol).all() and (g[at_lo & ~at_hi] >= -tol).all()
                and (g[at_hi & ~at_lo] <= tol).all())


def refine_active_set(hess: sp.csr_matrix, grad: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                      x: np.ndarray, y: np.ndarray, max_iter: int = 50,
                      callback: Callable[[str], Any] | None = None) -> np.ndarray | None:
    """Primal-dual active-set iterations (Hintermueller, Ito & Kunisch 2002) on the box QP,
    started from OSQP's primal x and dual y: fix the bound-active offsets, solve the
    remaining ones exactly from the sparse KKT system, update the sets from the signs of the
    multipliers and the bound violations, until the sets repeat. Returns the exact minimiser
    (KKT checked) or None if it does not settle. `callback(stage)` after each step."""
    fixed = lo == hi
    c = 1.0
    a_lo = (y + c * (x - lo) < 0) & ~fixed
    a_hi = (y + c * (x - hi) > 0) & ~fixed & ~a_lo
    reg = 1e-12 * float(hess.diagonal().max())
    for step in range(1, max_iter + 1):
        xn = x.copy()
        xn[a_lo] = lo[a_lo]
        xn[a_hi] = hi[a_hi]
        xn[fixed] = lo[fixed]
        free = ~(a_lo | a_hi | fixed)
        if free.any():
            fi = np.flatnonzero(free)
            hff = hess[fi][:, fi] + reg * sp.identity(len(fi), format="csr")
            rhs = -(grad[fi] + hess[fi] @ np.where(free, 0.0, xn))
            xn[fi] = spla.spsolve(hff.tocsc(), rhs)
        yn = -(hess @ xn + grad)
        yn[free] = 0.0
        new_lo = (yn + c * (xn - lo) < 0) & ~fixed
        new_hi = (yn + c * (xn - hi) > 0) & ~fixed & ~new_lo
        x, y = xn, yn
        if callback is not None:
            callback(f"active-set step {step}, {int(free.sum())} free offsets")
        if (new_lo == a_lo).all() and (new_hi == a_hi).all():
            return x if _kkt_ok(hess, grad, lo, hi, x) else None
        a_lo, a_hi = new_lo, new_hi
    return None


def solve_qp(hess: sp.spmatrix, grad: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             x0: np.ndarray | None = None,
             callback: Callable[[str], Any] | None = None) -> tuple[np.ndarray, int]:
    """argmin 1/2 x'Hx + g'x subject to lo <= x <= hi: OSQP, then (unless OSQP's own polish
    already gives a KKT point) the exact active-set refinement from OSQP's answer; returns
    (x, OSQP's ADMM iterations). Raises QPSolveError unless OSQP's status is "solved".
    `callback(stage)` after each OSQP solve and each refinement step (OSQP itself reports
    nothing until it ends)."""
    n = len(grad)
    grad = np.asarray(grad, dtype=np.float64)
    hess = sp.csr_matrix(hess)
    solver = osqp.OSQP()
    solver.setup(sp.triu(hess, format="csc"), grad, sp.identity(n, format="csc"), lo, hi,
                 **OSQP_SETTINGS)
    if x0 is not None:
        solver.warm_start(x=np.asarray(x0, dtype=np.float64))
    eps = float(OSQP_SETTINGS["eps_abs"])
    admm = 0
    while True:
        res = solver.solve(raise_error=False)
        admm += int(res.info.iter)
        if res.info.status_val != osqp.SolverStatus.OSQP_SOLVED or res.x is None:
            raise QPSolveError(f"OSQP did not solve the line's QP: status '{res.info.status}' "
                               f"after {res.info.iter} iterations (eps {eps:g})")
        x = np.clip(np.asarray(res.x, dtype=np.float64), lo, hi)
        if callback is not None:
            callback(f"OSQP at eps {eps:g}, {admm} ADMM iterations")
        if _kkt_ok(hess, grad, lo, hi, x):
            break
        exact = refine_active_set(hess, grad, lo, hi, x, np.asarray(res.y, dtype=np.float64),
                                  callback=callback)
        if exact is not None:
            x = exact
            break
        if eps <= EPS_FLOOR:
            SOLVE_STATS["unrefined"] += 1
            break
        eps /= 10.0  # tighten and go on from where OSQP is (it warm-starts itself)
        solver.update_settings(eps_abs=eps, eps_rel=eps)
    return x, admm


def _start(problem, init: np.ndarray | None) -> np.ndarray:
    if init is None:
        return problem.centre_offsets()
    o = np.asarray(init, dtype=np.float64)
    if o.shape != (problem.n,):
        raise InputError(f"init: needs {problem.n} offsets, got shape {o.shape}")
    return problem.clip(o)


def line_normals(q: np.ndarray, closed: bool) -> np.ndarray:
    """Unit normals (left of travel) of the polyline q from the tangent (a + b) / 2 of its unit
    segment vectors in and out (the track model's 5.1); an open line's ends use their one
    segment."""
    a = q - np.roll(q, 1, axis=0)
    b = np.roll(q, -1, axis=0) - q
    if not closed:
        a[0] = b[0]
        b[-1] = a[-1]
    a /= np.hypot(*a.T)[:, None]
    b /= np.hypot(*b.T)[:, None]
    t = a + b
    t /= np.hypot(*t.T)[:, None]
    return np.column_stack([-t[:, 1], t[:, 0]])


def curvature_model(track, ref: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """The linear curvature model around the reference offsets `ref`: (A, b, rows) such that
    kappa_rows ~= A o + b for any offsets o (see the module docstring)."""
    r = track.xy
    nv = track.normals
    n = track.n
    q = track.points(ref)
    nref = line_normals(q, track.closed)
    seg = np.roll(q, -1, axis=0) - q
    d = np.hypot(*seg.T)  # d[i]: reference segment i -> i+1
    rows = np.arange(n) if track.closed else np.arange(1, n - 1)
    prv = (rows - 1) % n
    nxt = (rows + 1) % n
    dp = d[prv]
    dn = d[rows]
    c = 2.0 / (dp + dn)
    ni = nref[rows]
    a_next = c * np.einsum("ij,ij->i", ni, nv[nxt]) / dn
    a_prev = c * np.einsum("ij,ij->i", ni, nv[prv]) / dp
    a_self = -c * np.einsum("ij,ij->i", ni, nv[rows]) * (1.0 / dn + 1.0 / dp)
    second = (r[nxt] - r[rows]) / dn[:, None] - (r[rows] - r[prv]) / dp[:, None]
    b = c * np.einsum("ij,ij->i", ni, second)
    m = len(rows)
    k = np.arange(m)
    a = sp.csr_matrix((np.concatenate([a_prev, a_self, a_next]),
                       (np.concatenate([k, k, k]), np.concatenate([prv, rows, nxt]))),
                      shape=(m, n))
    return a, b, rows


def kappa_jacobian(track, offsets: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix, np.ndarray]:
    """The exact discrete curvature (5.7) of the line at `offsets` and its Jacobian in the
    offsets: (kappa_rows, J, rows), J tridiagonal (kappa_i depends on o_{i-1}, o_i, o_{i+1})."""
    n = track.n
    nv = track.normals
    p = track.points(offsets)
    rows = np.arange(n) if track.closed else np.arange(1, n - 1)
    h = (rows - 1) % n
    j = (rows + 1) % n
    a = p[rows] - p[h]
    b = p[j] - p[rows]
    c = p[j] - p[h]
    la, lb, lc = np.hypot(*a.T), np.hypot(*b.T), np.hypot(*c.T)
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    den = la * lb * lc
    k = 2.0 * cross / den
    ua, ub, uc = a / la[:, None], b / lb[:, None], c / lc[:, None]
    kk = k[:, None]
    # d kappa / d P for P_h, P_i, P_j: 2 dX / den - kappa (dLa/La + dLb/Lb + dLc/Lc)
    g_h = (2.0 * np.column_stack([-b[:, 1], b[:, 0]]) / den[:, None]
           - kk * (-ua / la[:, None] - uc / lc[:, None]))
    g_i = (2.0 * np.column_stack([c[:, 1], -c[:, 0]]) / den[:, None]
           - kk * (ua / la[:, None] - ub / lb[:, None]))
    g_j = (2.0 * np.column_stack([-a[:, 1], a[:, 0]]) / den[:, None]
           - kk * (ub / lb[:, None] + uc / lc[:, None]))
    m = len(rows)
    r = np.arange(m)
    vals = np.concatenate([np.einsum("ij,ij->i", g_h, nv[h]), np.einsum("ij,ij->i", g_i, nv[rows]),
                           np.einsum("ij,ij->i", g_j, nv[j])])
    jac = sp.csr_matrix((vals, (np.concatenate([r, r, r]), np.concatenate([h, rows, j]))),
                        shape=(m, n))
    return k, jac, rows


def sum_kappa2(track, offsets: np.ndarray) -> float:
    """The exact discrete sum of kappa^2 (5.8) of the line with these offsets (the "curvature"
    objective: every vertex of a loop, the interior vertices of an open line)."""
    p = np.ascontiguousarray(track.points(offsets))
    k = np.empty(track.n)
    d = np.empty(track.n)
    geometry(p, track.closed, k, d)
    return float(np.dot(k, k))


def _qp_terms(a: sp.csr_matrix, b: np.ndarray, scale: float) -> tuple[sp.csc_matrix,
                                                                       np.ndarray]:
    """Hessian and gradient of sum (scale (A o + b))^2 in the form 1/2 o'Ho + g'o."""
    a = a * scale
    b = b * scale
    return (2.0 * (a.T @ a)).tocsc(), 2.0 * (a.T @ b)


def run_mincurv(problem, init: np.ndarray | None = None, *, iterations: int = 1,
                relinearise: str = "exact", tol_m: float = 1e-6,
                callback: ProgressCallback | None = None) -> MethodResult:
    """Minimum-curvature line: `iterations` QPs (see the module docstring). The first
    linearises the second-difference curvature model around `init` (default the centre line);
    later ones re-linearise around the previous line: `relinearise="exact"` (default)
    linearises the exact discrete curvature (Gauss-Newton, step halved until the exact
    sum kappa^2 decreases), "model" the same second-difference model as the first (TUM's
    iterative form). Stops early once no offset moves by more than `tol_m`.

    Returns offsets, value (problem.evaluate), evaluations (QPs solved), iterations, history
    (exact sum kappa^2 of each iterate), info qp_iterations (OSQP's ADMM total) and
    best_iteration (1-based: the iterate returned, the lowest sum kappa^2), and a message on
    how the iterations ended and whether each QP was made exact. Status LIMIT: more than one
    iteration asked for and the last still moved the line by more than `tol_m`. `callback`
    gets a Progress after each OSQP solve, refinement step and QP."""
    if not (isinstance(iterations, (int, np.integer)) and iterations >= 1):
        raise InputError(f"mincurv: iterations must be an integer >= 1, got {iterations}")
    if relinearise not in ("exact", "model"):
        raise InputError(f"mincurv: relinearise must be 'exact' or 'model', got {relinearise!r}")
    track = problem.track
    lo, hi, pin_idx, pin_val = pinned_bounds(problem)
    ref = finish_offsets(_start(problem, init), lo, hi, pin_idx, pin_val)
    scale = float(np.median(np.hypot(*np.diff(track.points(ref), axis=0).T))) ** 2
    history: list[float] = []
    best_o, best_v, best_it = ref, np.inf, 0
    admm = 0
    done = 0
    cur = np.inf
    unrefined = SOLVE_STATS["unrefined"]
    for it in range(1, iterations + 1):
        report = _qp_reporter(callback, "mincurv", it, iterations)
        if it == 1 or relinearise == "model":
            a, b, _ = curvature_model(track, ref)
        else:
            k0, a, _ = kappa_jacobian(track, ref)
            b = k0 - a @ ref
        hess, grad = _qp_terms(a, b, scale)
        x, k = solve_qp(hess, grad, lo, hi, x0=ref, callback=report)
        admm += k
        done = it
        o = finish_offsets(x, lo, hi, pin_idx, pin_val)
        s2 = sum_kappa2(track, o)
        if it > 1 and relinearise == "exact":
            step = 1.0
            while s2 >= cur and step > 1e-3:  # backtrack along the Gauss-Newton step
                step /= 2.0
                o = finish_offsets(ref + step * (x - ref), lo, hi, pin_idx, pin_val)
                s2 = sum_kappa2(track, o)
            if s2 >= cur:
                o, s2 = ref, cur
        history.append(s2)
        if s2 < best_v:
            best_o, best_v, best_it = o, s2, it
        if callback is not None:
            callback(Progress("mincurv", f"QP {it}/{iterations} done, sum kappa^2 (1/m^2)", s2,
                              it / iterations))
        moved = float(np.max(np.abs(o - ref)))
        ref, cur = o, s2
        if moved <= tol_m:
            break
    status, message = _qp_ending(done, iterations, moved, tol_m,
                                 SOLVE_STATS["unrefined"] - unrefined)
    if iterations > 1:
        message += f"; the lowest sum kappa^2 at iterate {best_it}"
    return MethodResult(best_o, problem.evaluate(best_o), done, done, status, message,
                        tuple(history), {"qp_iterations": admm, "best_iteration": best_it})


def _qp_reporter(callback: ProgressCallback | None, method: str, it: int,
                 iterations: int) -> Callable[[str], None] | None:
    """solve_qp's callback for QP `it` of `iterations`: a Progress per OSQP solve and
    refinement step, at the fraction done before this QP."""
    if callback is None:
        return None

    def report(stage: str) -> None:
        callback(Progress(method, f"QP {it}/{iterations}: {stage}", None,
                          (it - 1) / iterations))

    return report


def _qp_ending(done: int, iterations: int, moved: float, tol_m: float,
               unrefined: int) -> tuple[int, str]:
    """(status, message) of a run of `done` QPs: how the iterations ended and whether each
    QP's answer was made exact."""
    message = f"{done} QP{'s' if done > 1 else ''}"
    status = SUCCESS
    if iterations > 1:
        if moved <= tol_m:
            message += f", converged (no offset moved more than {tol_m:g} m)"
        else:
            status = LIMIT
            message += f", stopped at iterations={iterations} (last move {moved:.3g} m)"
    if unrefined:
        message += (f"; {unrefined} kept OSQP's answer at eps {EPS_FLOOR:g} (the active-set "
                    f"refinement did not settle)")
    else:
        message += "; each exact (KKT conditions checked)"
    return status, message


def _segment_system(track) -> tuple[sp.csr_matrix, np.ndarray]:
    """(M, D) with the stacked segment vectors P_{i+1} - P_i = M o + D (x rows then y rows)."""
    n = track.n
    r = track.xy
    nv = track.normals
    i = np.arange(n) if track.closed else np.arange(n - 1)
    j = (i + 1) % n
    m = len(i)
    k = np.arange(m)
    blocks = []
    for c in (0, 1):
        blocks.append(sp.csr_matrix((np.concatenate([nv[j, c], -nv[i, c]]),
                                     (np.concatenate([k, k]), np.concatenate([j, i]))),
                                    shape=(m, n)))
    d = r[j] - r[i]
    return sp.vstack(blocks, format="csr"), np.concatenate([d[:, 0], d[:, 1]])


def run_shortest(problem, init: np.ndarray | None = None, *, iterations: int = 1,
                 tol_m: float = 1e-6,
                 callback: ProgressCallback | None = None) -> MethodResult:
    """Shortest line: minimise the sum of squared segment lengths subject to the bounds (and
    pins); `iterations > 1` re-weights each segment by 1 / its previous length (majorise-
    minimise towards the true length, never longer from one iteration to the next). Returns
    offsets, value, evaluations (QPs solved), iterations, history (true length of each
    iterate), info qp_iterations, status and message as run_mincurv's."""
    if not (isinstance(iterations, (int, np.integer)) and iterations >= 1):
        raise InputError(f"shortest: iterations must be an integer >= 1, got {iterations}")
    track = problem.track
    lo, hi, pin_idx, pin_val = pinned_bounds(problem)
    o = finish_offsets(_start(problem, init), lo, hi, pin_idx, pin_val)
    msys, dvec = _segment_system(track)
    m = len(dvec) // 2
    seg0 = np.hypot(dvec[:m], dvec[m:])
    history: list[float] = []
    admm = 0
    done = 0
    unrefined = SOLVE_STATS["unrefined"]
    for it in range(1, iterations + 1):
        if it == 1:
            w = np.full(m, 1.0 / float(np.median(seg0)))  # plain squares (scaled to metres)
        else:
            e = msys @ o + dvec
            w = 1.0 / np.maximum(np.hypot(e[:m], e[m:]), 1e-9)
        ww = sp.diags(np.concatenate([w, w]))
        hess = (2.0 * (msys.T @ ww @ msys)).tocsc()
        grad = 2.0 * (msys.T @ (ww @ dvec))
        x, k = solve_qp(hess, grad, lo, hi, x0=o,
                        callback=_qp_reporter(callback, "shortest", it, iterations))
        admm += k
        done = it
        new = finish_offsets(x, lo, hi, pin_idx, pin_val)
        e = msys @ new + dvec
        length = float(np.hypot(e[:m], e[m:]).sum())
        history.append(length)
        if callback is not None:
            callback(Progress("shortest", f"QP {it}/{iterations} done, length (m)", length,
                              it / iterations))
        moved = float(np.max(np.abs(new - o)))
        o = new
        if moved <= tol_m:
            break
    status, message = _qp_ending(done, iterations, moved, tol_m,
                                 SOLVE_STATS["unrefined"] - unrefined)
    return MethodResult(o, problem.evaluate(o), done, done, status, message, tuple(history),
                        {"qp_iterations": admm})
