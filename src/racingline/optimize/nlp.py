"""A reference optimizer: the minimum-time line as one nonlinear program (direct transcription).

The line's offsets o_i (bounds 5.3) and the speeds v_i at its vertices are all decision
variables of one NLP, solved by IPOPT through CasADi (SX expressions, `nlpsol`, exact Hessian)
with the SPRAL linear solver bundled with CasADi, the project's choice (MUMPS, IPOPT's default,
was reported 18 times slower on an earlier lap problem), with METIS ordering and no scaling
(SPRAL's default matching-based scaling redid its analysis at every iteration: 2.6 times
slower on Budapest), and the monotone barrier strategy from
a small barrier parameter (the adaptive one took 3-30 times more iterations). The constraints are
the lap-time model's own (see `racingline.laptime`), written smoothly:

- geometry as expressions of the offsets, P_i = R_i + o_i n_i: d_i = |P_{i+1} - P_i| and the
  squared curvature of the circle through P_{i-1}, P_i, P_{i+1},
  kappa_i^2 = 4 cross(a, b)^2 / (|a|^2 |b|^2 |c|^2), so no |kappa| (and no sign) appears;
- per segment i -> i+1, with w = v^2 and a_grip,i = mu_i (g + k_df w_i):
  drive (2.16, constant power)  v_i ((w_{i+1} - w_i) / (2 d_i) + k_d w_i) <= P/m;
  traction on the friction circle at the segment start (2.15, 2.16), through a variable
  alpha_i >= 0:  (w_{i+1} - w_i) / (2 d_i) <= alpha_i,  alpha_i^2 + (w_i kappa_i)^2 <= a_grip,i^2;
  braking at the segment end (2.17), through beta_i >= 0:
  (w_i - w_{i+1}) / (2 d_i) - k_d w_{i+1} <= beta_i,
  beta_i^2 + (w_{i+1} kappa_{i+1})^2 <= a_grip,i+1^2.
  Each circle is written in norm form, sqrt(alpha^2 + (w kappa)^2 + delta^2) <=
  sqrt(a_grip^2 + delta^2) with delta = mu g (FRICTION_DELTA): the same set, smooth, and
  scaled like an acceleration. The squared form (alpha^2 + (w kappa)^2 - a_grip^2 <= 0) grows
  with the downforce car's a_grip^2 and left IPOPT at its iteration limit, infeasible or in a
  failed restoration on 7 of the 13 shared tracks with the formula car; the norm form
  converges (Solve_Succeeded) on all 13 x 3, most in fewer iterations (delta = 0.1 mu g
  converged on 11 of 13 formula cases, 0.3 mu g on 11 and crashed once).
  The two circles also give the grip limit w_i |kappa_i| <= a_grip,i (3.2) at every vertex, as
  alpha, beta >= 0; the pair (w_{i+1} - w_i <= 2 d_i a_a) is exactly the model's
  a_a = min(drive, a_grip,t) and its braking bound exactly a_grip,t + k_d v^2;
- objective: sum 2 d_i / (v_i + v_{i+1}) (5.5, 5.6), plus a negligible cost on alpha and beta
  (the mean of alpha and beta, in g, times 1e-6 of the start's lap time) that makes them unique
  where their constraint is slack; `nlp_time_s` is the time term alone. The decision speeds are
  squared speeds w_i (fewer iterations than speeds v_i: the time is convex in them and the
  accelerations linear).

Under the car model (`problem.model == "car"`) the same variables carry the car's envelope as
the passes read it instead (`nlp_car`: the engine's drive, traction and braking from its tables
at the segment's start and end, the corner limit at every vertex, the up-shifts' cost), its
tables interpolated with rounded corners (IPOPT does not converge on the kinks of the passes'
linear interpolation) and IPOPT's tolerance 1e-6.

Modes as in the model: "flying" is periodic (indices wrap); "standing" starts at rest at vertex
0 and ends at a free speed back at vertex 0 (one more speed node); "open" starts at rest at the
first vertex and ends at the last, with no wrap (its end vertices have kappa = 0). Variables are
scaled to O(1) (speeds by a reference speed, alpha and beta in g), constraints by their natural
size (P/m, g, mu g). Pins (`problem.pins`, (vertex, offset) pairs) fix offsets. The start
is `init` (else the centre line) with the passes' speed profile on it.

Why a yardstick, not the answer: the speeds are free here, while the model's explicit forward
pass gains no acceleration in the segment leaving a point at its grip limit; so the NLP finds a
slightly faster speed profile than the passes on the same line, and its objective
(`nlp_time_s`) is a slightly optimistic figure. The result's `value` is therefore the passes'
lap time of the NLP's line (`problem.evaluate`), the figure to compare with other methods.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..kernels.road import RD_C, RD_E, RD_GN, RD_GT, RD_GY, RD_KV, RD_S, RD_SEC
from ..laptime import lap_time
from ..road import road_of
from ..vehicle import G
from .nlp_car import (
    CAR_TOL,
    INTERPOLANTS,
    Road3,
    car_constraints,
    shift_charges,
    traction_start,
)
from .problem import LineProblem
from .result import FAILED, LIMIT, SUCCESS, MethodResult, Progress, ProgressCallback

#: the lowest speed a moving node may take, m/s (keeps 1 / (v_i + v_{i+1}) finite)
V_MIN = 0.5
#: IPOPT's first barrier parameter: the start (the passes' profile) is feasible and near
#: optimal in the speeds, so a small one; the adaptive strategy took 3-30x more iterations
MU_INIT = 1e-5
#: how far IPOPT may push the start off its bounds (its default 1e-2 moves offsets at the track
#: edge by centimetres, which breaks the start's feasibility at every apex: measured, Austin/gt
#: then ended "Infeasible_Problem_Detected", with 1e-6 it converged in 257 iterations)
BOUND_PUSH = 1e-6
#: where IPOPT crashed (`run_isolated`), it is tried again from the start's speeds times this
CRASH_SPEED_SCALE = 0.99
#: delta of the friction circles' norm form, in mu g (see the module's docstring)
FRICTION_DELTA = 1.0
#: the cost of alpha and beta, relative to the lap time (per segment, per g)
PENALTY = 1e-6


def _speed_init(problem: LineProblem, offsets: np.ndarray) -> np.ndarray:
    """The passes' speed profile on the line with these offsets (node speeds as the NLP has
    them: for a standing lap one more, the end speed back at vertex 0)."""
    track, car = problem.track, problem.vehicle
    lap = lap_time(problem.points(offsets), car, mode=problem.mode, mu_scale=track.mu_scale,
                   model=problem.model, road=road_of(track))
    v = np.asarray(lap.v_mps, dtype=np.float64)
    if problem.mode == "standing":
        # the end speed at vertex 0: the last vertex's speed is a fair guess
        v = np.append(v, v[-1])
    return v


def run(problem: LineProblem, init: np.ndarray | None = None, *, max_iter: int = 3000,
        tol: float | None = None, print_level: int = 0, speed_scale: float = 1.0,
        mu_init: float = MU_INIT, mu_strategy: str = "monotone", hessian: str = "exact",
        spral_order: str = "metis", spral_scaling: str = "none", bound_push: float = BOUND_PUSH,
        envelope_interp: str = "smooth", envelope_fallback: str | None = "bspline",
        callback: ProgressCallback | None = None) -> MethodResult:
    """Solve the minimum-time line as one NLP from offsets `init` (None: the centre line);
    under the car model, where IPOPT does not converge with `envelope_interp`, once more from
    the same start with `envelope_fallback` (None: not), whose result counts if it converged
    (the two interpolants failed on different cases of the 39: nlp_car). The message then
    names both. Everything else as `solve`."""
    settings = dict(max_iter=max_iter, tol=tol, print_level=print_level,
                    speed_scale=speed_scale, mu_init=mu_init, mu_strategy=mu_strategy,
                    hessian=hessian, spral_order=spral_order, spral_scaling=spral_scaling,
                    bound_push=bound_push, callback=callback)
    if envelope_fallback is not None and envelope_fallback not in INTERPOLANTS:
        raise InputError(f"envelope_fallback: '{envelope_fallback}' is not one of "
                         f"{', '.join(INTERPOLANTS)}")
    res = solve(problem, init, envelope_interp=envelope_interp, **settings)
    if (problem.model != "car" or res.status == SUCCESS or envelope_fallback is None
            or envelope_fallback == envelope_interp):
        return res
    again = solve(problem, init, envelope_interp=envelope_fallback, **settings)
    if again.status != SUCCESS:
        return res
    return again.replace(message=f"{envelope_interp}: {res.message}; {envelope_fallback}: "
                         f"{again.message}",
                         info={**again.info, "solve_s": res.info["solve_s"]
                               + again.info["solve_s"]})


def solve(problem: LineProblem, init: np.ndarray | None = None, *, max_iter: int = 3000,
          tol: float | None = None, print_level: int = 0, speed_scale: float = 1.0,
          mu_init: float = MU_INIT, mu_strategy: str = "monotone", hessian: str = "exact",
          spral_order: str = "metis", spral_scaling: str = "none",
          bound_push: float = BOUND_PUSH, envelope_interp: str = "smooth",
          callback: ProgressCallback | None = None) -> MethodResult:
    """Solve the minimum-time line as one NLP from offsets `init` (None: the centre line).

    Returns offsets (within the bounds), value (the passes' lap time of that line,
    problem.evaluate), iterations, evaluations (= iterations), status (0 when IPOPT converged,
    `ipopt_status`), message (IPOPT's return status, "Solve_Succeeded" when it converged) and
    info nlp_time_s (IPOPT's objective, slightly optimistic), solve_s and v_mps (the NLP's own
    speed at each vertex). `callback` gets a Progress at each IPOPT iteration (through
    CasADi's iteration callback, which only reads the iterate). The other keywords are
    IPOPT's settings as measured
    here (mu_init, mu_strategy, bound_push, hessian "exact" or "limited-memory", SPRAL's
    spral_order and spral_scaling) and speed_scale, a factor on the start's speeds (below 1
    starts inside the speed constraints); under the car model (`problem.model`, constraints
    in `nlp_car`), envelope_interp, how its tables are interpolated (nlp_car.INTERPOLANTS:
    "smooth", the passes' linear interpolation with rounded corners; "linear"; "bspline", cubic
    through the same nodes), and tol defaults to nlp_car.CAR_TOL (1e-8 for the point
    mass)."""
    try:
        import casadi as ca
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise InputError("method 'nlp' needs CasADi: pip install racingline[nlp]") from err
    if problem.objective != "time":
        raise InputError(f"method 'nlp' minimises lap time only, not '{problem.objective}'")
    if envelope_interp not in INTERPOLANTS:
        raise InputError(f"envelope_interp: '{envelope_interp}' is not one of "
                         f"{', '.join(INTERPOLANTS)}")
    t0 = time.perf_counter()
    if callback is not None:
        callback(Progress("nlp", "building the NLP"))
    track = problem.track
    n = problem.n
    mode = problem.mode
    lo, hi = (np.array(b, dtype=np.float64) for b in problem.bounds)
    for idx, off in getattr(problem, "pins", ()):
        i = int(idx)
        if not 0 <= i < n:
            raise InputError(f"pin: vertex {idx} is not on the track (0..{n - 1})")
        if not lo[i] - 1e-9 <= off <= hi[i] + 1e-9:
            raise InputError(f"pin: offset {off} at vertex {i} is outside its bounds "
                             f"[{lo[i]:.3f}, {hi[i]:.3f}]")
        lo[i] = hi[i] = min(max(float(off), lo[i]), hi[i])
    if init is None:
        o0 = problem.centre_offsets()
    else:
        o0 = np.asarray(init, dtype=np.float64)
        if o0.shape != (n,):
            raise InputError(f"init: needs {n} offsets, got {o0.shape}")
    o0 = np.clip(o0, lo, hi)
    v_init = _speed_init(problem, o0)

    ka = problem.kernel_args
    closed, mu_v, kdf, kd, pm = ka.closed, ka.mu, ka.kdf, ka.kd, ka.pm
    env = np.asarray(ka.env, dtype=np.float64)
    car_model = env.shape[0] > 0  # the car's envelope (kernels.envelope); empty: point mass
    road = np.asarray(ka.road, dtype=np.float64)  # a 3-D road's terms (kernels.road)
    road3 = road.shape[0] > 0
    mu_v = np.asarray(mu_v, dtype=np.float64)
    r = np.asarray(track.xy, dtype=np.float64)
    nrm = np.asarray(track.normals, dtype=np.float64)

    # speed nodes: flying n (wrapping); standing n + 1 (node n = vertex 0 at the end); open n
    if mode == "flying":
        nodes, m = n, n
        vert = np.arange(n)  # the vertex of each node
        sa, sb = np.arange(n), (np.arange(n) + 1) % n
    elif mode == "standing":
        nodes, m = n + 1, n
        vert = np.append(np.arange(n), 0)
        sa, sb = np.arange(n), np.arange(1, n + 1)
    else:
        nodes, m = n, n - 1
        vert = np.arange(n)
        sa, sb = np.arange(n - 1), np.arange(1, n)
    at_rest = mode != "flying"  # node 0 is at rest (a constant, not a variable)

    f_ref = float(problem.evaluate(o0))
    v_ref = max(float(np.max(v_init)), 1.0)
    o = ca.SX.sym("o", n)
    nv = nodes - 1 if at_rest else nodes
    xv = ca.SX.sym("v", nv)
    xa = ca.SX.sym("alpha", m)
    xb = ca.SX.sym("beta", m)

    # geometry, vectorised: P_i, a = P_i - P_{i-1}, b = P_{i+1} - P_i, c = P_{i+1} - P_{i-1}
    px = ca.DM(r[:, 0]) + o * ca.DM(nrm[:, 0])
    py = ca.DM(r[:, 1]) + o * ca.DM(nrm[:, 1])
    nxt = list(np.r_[1:n, 0])
    prv = list(np.r_[n - 1, 0:n - 1])
    bx, by = px[nxt] - px, py[nxt] - py  # segment i -> i+1
    ax, ay = bx[prv], by[prv]  # segment i-1 -> i
    cx, cy = px[nxt] - px[prv], py[nxt] - py[prv]
    b2 = bx * bx + by * by
    a2 = b2[prv]
    c2 = cx * cx + cy * cy
    cross = ax * by - ay * bx
    k2 = 4.0 * cross * cross / (a2 * b2 * c2)  # kappa_i^2
    ksg = 2.0 * cross / ca.sqrt(a2 * b2 * c2)  # kappa_i, signed (the 3-D road's terms)
    if not closed:
        ends = np.ones(n)
        ends[[0, n - 1]] = 0.0
        k2 = k2 * ca.DM(ends)
        ksg = ksg * ca.DM(ends)
    d = ca.sqrt(b2)  # d_i, segment i -> i+1
    if road3:
        d = d * ca.DM(road[RD_SEC])  # the path's length

    w = ca.vertcat(ca.DM.zeros(1), v_ref**2 * xv) if at_rest else v_ref**2 * xv
    wa, wb = w[list(sa)], w[list(sb)]
    va, vb = ca.sqrt(wa), ca.sqrt(wb)
    ds = d[list(sa)]  # the segment i's length (segment index = its start vertex)
    ka2 = k2[list(vert[sa])]
    kb2 = k2[list(vert[sb])]
    mua = ca.DM(mu_v[vert[sa]])
    mub = ca.DM(mu_v[vert[sb]])
    alpha, beta = G * xa, G * xb
    dw = (wb - wa) / (2.0 * ds)  # the segment's longitudinal acceleration
    if car_model:
        charges = shift_charges(track.points(o0), closed, mu_v, kdf, kd, pm, int(ka.mode), env,
                                road)
        terms = None
        if road3:  # racingline.road's terms at each speed node and segment end
            def node(k):
                return ca.DM(road[k][vert])

            kn = ksg[list(vert)]
            terms = Road3(w * (kn * node(RD_C) + node(RD_E)) + node(RD_GY),
                          node(RD_GN) + (node(RD_KV) - kn * node(RD_S)) * w,
                          ca.DM(road[RD_GT][vert[sa]]), ca.DM(road[RD_GT][vert[sb]]))
        g = car_constraints(ca, env, envelope_interp, w, k2, vert, sa, sb, at_rest, mu_v, kd,
                            alpha, beta, dw, FRICTION_DELTA, charges, terms)
    elif road3:  # the point mass on a 3-D road: racingline.road's terms at each vertex
        ia, ib = list(vert[sa]), list(vert[sb])

        def rows(k):
            return ca.DM(road[k][vert[sa]]), ca.DM(road[k][vert[sb]])

        (gna, gnb), (kva, kvb), (gya, gyb), (gta, gtb), (cca, ccb), (ssa, ssb), (eea, eeb) = (
            rows(k) for k in (RD_GN, RD_KV, RD_GY, RD_GT, RD_C, RD_S, RD_E))
        kpa, kpb = ksg[ia], ksg[ib]
        aga = mua * (gna + (kdf + kva - kpa * ssa) * wa)
        agb = mub * (gnb + (kdf + kvb - kpb * ssb) * wb)
        fya = wa * (kpa * cca + eea) + gya
        fyb = wb * (kpb * ccb + eeb) + gyb
        g_pow = va * (dw + gta + kd * wa) / pm - 1.0
        if at_rest:
            g_pow = g_pow[1:]
        g_acc = (dw + gta - alpha) / G
        g_brk = (-dw - kd * wb - gtb - beta) / G
        dl2 = ca.DM((FRICTION_DELTA * mu_v * G) ** 2)
        dla, dlb = dl2[ia], dl2[ib]
        mug = ca.DM(mu_v * G)
        g_acc_c = (ca.sqrt(alpha * alpha + fya * fya + dla) - ca.sqrt(aga * aga + dla)) \
            / mug[ia]
        g_brk_c = (ca.sqrt(beta * beta + fyb * fyb + dlb) - ca.sqrt(agb * agb + dlb)) \
            / mug[ib]
        g = ca.vertcat(g_pow, g_acc, g_acc_c, g_brk, g_brk_c)
    else:  # the point mass (the thesis's model)
        aga = mua * (G + kdf * wa)
        agb = mub * (G + kdf * wb)
        g_pow = va * (dw + kd * wa) / pm - 1.0
        if at_rest:
            g_pow = g_pow[1:]  # from rest only grip limits the first segment (as the model)
        g_acc = (dw - alpha) / G
        g_brk = (-dw - kd * wb - beta) / G
        # the friction circles in norm form, |(alpha, w kappa, delta)| <= |(a_grip, delta)|
        dl2 = ca.DM((FRICTION_DELTA * mu_v * G) ** 2)
        dla, dlb = dl2[list(vert[sa])], dl2[list(vert[sb])]
        mug = ca.DM(mu_v * G)
        g_acc_c = (ca.sqrt(alpha * alpha + wa * wa * ka2 + dla) - ca.sqrt(aga * aga + dla)) \
            / mug[list(vert[sa])]
        g_brk_c = (ca.sqrt(beta * beta + wb * wb * kb2 + dlb) - ca.sqrt(agb * agb + dlb)) \
            / mug[list(vert[sb])]
        g = ca.vertcat(g_pow, g_acc, g_acc_c, g_brk, g_brk_c)
    f_time = ca.sum1(2.0 * ds / (va + vb))
    # a tiny cost on alpha and beta makes them unique (the least that the speeds need)
    f = f_time + PENALTY * f_ref * ca.sum1(xa + xb) / m

    x = ca.vertcat(o, xv, xa, xb)
    time_of = ca.Function("time_of", [x], [f_time])
    hook = {} if callback is None else {
        "iteration_callback": _iteration_hook(ca, int(x.shape[0]), int(g.shape[0]), callback)}
    solver = ca.nlpsol("racingline_nlp", "ipopt", {"x": x, "f": f, "g": g}, {
        **hook,
        "ipopt.linear_solver": "spral",
        "ipopt.spral_order": str(spral_order),
        "ipopt.spral_scaling": str(spral_scaling),
        "ipopt.max_iter": int(max_iter),
        "ipopt.tol": float((CAR_TOL if car_model else 1e-8) if tol is None else tol),
        "ipopt.print_level": int(print_level),
        "ipopt.mu_strategy": str(mu_strategy),
        "ipopt.hessian_approximation": str(hessian),
        "ipopt.mu_init": float(mu_init),
        "ipopt.bound_push": float(bound_push),
        "ipopt.bound_frac": float(bound_push),
        "ipopt.slack_bound_push": float(bound_push),
        "ipopt.slack_bound_frac": float(bound_push),
        "ipopt.sb": "yes",
        "ipopt.print_timing_statistics": "yes" if print_level >= 5 else "no",
        "print_time": False,
    })

    # start: the offsets, the passes' speeds on them, alpha and beta from those speeds
    w0 = (speed_scale * v_init)**2
    da = track.points(o0)
    seg = np.hypot(*(np.roll(da, -1, axis=0) - da).T)[sa]
    if road3:
        seg = seg * road[RD_SEC][sa]
    acc0 = (w0[sb] - w0[sa]) / (2.0 * seg)
    if car_model:  # the car's traction holds the drag too (and the up-shifts' cost)
        climb = road[RD_GT][vert[sa]] if road3 else 0.0
        a_init = traction_start(env, w0[sa], acc0 + climb, kd, charges[vert[sa]]) / G
    elif road3:
        a_init = np.maximum(acc0 + road[RD_GT][vert[sa]], 0.0) / G
    else:
        a_init = np.maximum(acc0, 0.0) / G
    if road3:
        b_init = np.maximum(-acc0 - kd * w0[sb] - road[RD_GT][vert[sb]], 0.0) / G
    else:
        b_init = np.maximum(-acc0 - kd * w0[sb], 0.0) / G
    xv0 = (w0[1:] if at_rest else w0) / v_ref**2
    x0 = np.concatenate([o0, np.maximum(xv0, (V_MIN / v_ref)**2), a_init, b_init])
    inf = np.inf
    lbx = np.concatenate([lo, np.full(nv, (V_MIN / v_ref)**2), np.zeros(2 * m)])
    ubx = np.concatenate([hi, np.full(nv, inf), np.full(2 * m, inf)])
    ng = int(g.shape[0])
    if callback is not None:
        callback(Progress("nlp", "IPOPT starts"))
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.full(ng, -inf), ubg=np.zeros(ng))
    stats = solver.stats()
    xs = np.asarray(sol["x"]).ravel()
    offsets = np.clip(xs[:n], lo, hi)
    w_sol = v_ref**2 * xs[n:n + nv]
    if at_rest:
        w_sol = np.concatenate([[0.0], w_sol])
    v_sol = np.sqrt(np.maximum(w_sol[:n], 0.0))
    iters = int(stats.get("iter_count", 0))
    status = str(stats.get("return_status", "unknown"))
    return MethodResult(offsets, problem.evaluate(offsets), iters, iters, ipopt_status(status),
                        status, info={"nlp_time_s": float(time_of(sol["x"])),
                                      "solve_s": time.perf_counter() - t0, "v_mps": v_sol})


def ipopt_status(return_status: str) -> int:
    """The scipy-style status of IPOPT's return status: SUCCESS when it converged (to its
    tolerance or its acceptable one), LIMIT at an iteration or time limit, else FAILED."""
    if return_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        return SUCCESS
    if return_status.startswith("Maximum_"):
        return LIMIT
    return FAILED


def _iteration_hook(ca: Any, nx: int, ng: int, callback: ProgressCallback) -> Any:
    """A CasADi iteration callback that gives `callback` a Progress (IPOPT's iteration and
    objective) at each IPOPT iteration; it only reads the iterate, so the solve is the same."""

    class Hook(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.iteration = 0
            self.construct("racingline_nlp_progress", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg: list) -> list:
            value = float(arg[ca.nlpsol_out().index("f")])
            callback(Progress("nlp", f"IPOPT iteration {self.iteration}", value))
            self.iteration += 1
            return [0]

    return Hook()


def _serve(path: str, fd: int = -1) -> None:
    """The child's side of `run_isolated`: (problem, init, options) from the pickle at path,
    the result (or the exception) written back to path + '.out'; with fd >= 0, each IPOPT
    iteration's progress goes to that pipe as one line (objective, then the stage)."""
    import os
    import pickle

    with open(path, "rb") as fh:
        problem, init, options = pickle.load(fh)
    pipe = os.fdopen(fd, "w", buffering=1) if fd >= 0 else None

    def relay(event: Progress) -> None:
        try:
            pipe.write(f"{event.value!r} {event.stage}\n")
        except (OSError, ValueError):  # the parent stopped listening: the solve goes on
            pass

    try:
        out = ("ok", run(problem, init, callback=None if pipe is None else relay, **options))
    except BaseException as err:  # noqa: BLE001 - everything goes back to the parent
        out = ("error", err)
    finally:
        if pipe is not None:
            try:
                pipe.close()
            except OSError:
                pass
    with open(path + ".out", "wb") as fh:
        pickle.dump(out, fh)


def run_isolated(problem: LineProblem, init: np.ndarray | None = None, *,
                 callback: ProgressCallback | None = None, **options: Any) -> MethodResult:
    """`run` in a child process, so that a crash inside IPOPT cannot take the caller down.

    IPOPT 3.14.19 (as bundled with CasADi 3.8, with SPRAL) was seen to die of a segmentation
    fault in a restoration phase (BrandsHatch, formula car, after 2181 iterations; Norisring,
    formula, point mass, from mintime's line, at iteration 74). Then the solve is tried once
    more from the same line with its speeds scaled by CRASH_SPEED_SCALE (inside the speed
    constraints: on Norisring Solve_Succeeded in 259 iterations), the message saying so; if
    that crashes too, this returns the start line with status FAILED and the message
    "Crashed (exit status N)" instead of killing the program.
    The child is a fresh interpreter (`python -c`, the job and its answer pickled through a
    temporary folder), which costs a second or two. With a `callback`, the child sends each
    IPOPT iteration's progress back through a pipe, and `callback` gets it here as it comes."""
    t0 = time.perf_counter()
    res, code = _in_child(problem, init, callback, options)
    if res is not None:
        return res
    again = dict(options, speed_scale=CRASH_SPEED_SCALE * options.get("speed_scale", 1.0))
    res, code2 = _in_child(problem, init, callback, again)
    if res is not None:
        return res.replace(message=f"Crashed (exit status {code}); from "
                           f"{CRASH_SPEED_SCALE:g} of the start's speeds: {res.message}")
    o0 = problem.centre_offsets() if init is None else init
    o0 = problem.clip(np.asarray(o0, dtype=np.float64))
    return MethodResult(o0, problem.evaluate(o0), 0, 0, FAILED,
                        f"Crashed (exit status {code}, then {code2})",
                        info={"nlp_time_s": float("nan"), "solve_s": time.perf_counter() - t0,
                              "v_mps": _speed_init(problem, o0)[:problem.n]})


def _in_child(problem: LineProblem, init: np.ndarray | None,
              callback: ProgressCallback | None, options: dict
              ) -> tuple[MethodResult | None, int]:
    """`run_isolated`'s one child: its result, or None and its exit status if it crashed."""
    import os
    import pickle
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory(prefix="racingline-nlp-") as tmp:
        path = str(Path(tmp) / "job.pickle")
        with open(path, "wb") as fh:
            pickle.dump((problem, init, options), fh)
        read_fd, write_fd = os.pipe() if callback is not None else (-1, -1)
        if callback is not None:
            callback(Progress("nlp", "starting IPOPT's process"))
        code = f"from racingline.optimize.nlp import _serve; _serve({path!r}, {write_fd})"
        proc = subprocess.Popen([sys.executable, "-c", code],
                                pass_fds=() if write_fd < 0 else (write_fd,))
        try:
            if callback is not None:
                os.close(write_fd)
                with os.fdopen(read_fd) as pipe:
                    for line in pipe:
                        value, _, stage = line.rstrip("\n").partition(" ")
                        callback(Progress("nlp", stage,
                                          None if value == "None" else float(value)))
            proc.wait()
        finally:
            if proc.poll() is None:  # the caller was interrupted: stop the solve too
                proc.kill()
                proc.wait()
        try:
            with open(path + ".out", "rb") as fh:
                kind, payload = pickle.load(fh)
        except (OSError, EOFError, pickle.UnpicklingError):
            kind, payload = "crash", None
    if kind == "ok":
        return payload, 0
    if kind == "error":
        raise payload
    return None, proc.returncode
