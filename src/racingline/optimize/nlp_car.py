"""The NLP reference's constraints under the car model: its g-g-V envelope as CasADi expressions.

`nlp.run` writes the same per-segment limits as the passes read them (`kernels.passes` with the
envelope `kernels.envelope`), with w = v^2, dw = (w_{i+1} - w_i) / (2 d_i), s = mu_i / mu_car
and the lateral share f^2 = (w kappa)^2 / (s ay_max(w))^2 (kappa^2 is an expression of the
offsets):

- drive at the segment start: dw <= a(F(w_i), w_i), the engine's force in the gear held;
  an up-shift band's cost in the share the passes' gearbox charges each segment of the start
  line (`shift_charges`: a fixed schedule; it changes with the line only where a corner's
  slowest speed is near a down-shift speed or the speed climbs back into a charged band);
- traction at the segment start: dw <= a(alpha_i, w_i), alpha_i <= s_i sqrt(A^2(w_i, f_i^2)),
  where a(fx, w) = fx - k_d w less the up-shifts' cost (`kernels.envelope.shift_loss`, which
  grows with fx: so min(F, tyres) splits into the two constraints);
- braking at the segment end: -dw - k_d w_{i+1} <= beta_i,
  beta_i <= s_{i+1} sqrt(B^2(w_{i+1}, f_{i+1}^2));
- the corner limit at every speed node: w |kappa| <= s ay_max(w).

The roots are in the point mass's norm form (|(alpha, delta)| <= |(s sqrt(A^2), delta)|,
|(w kappa, delta)| <= |(s ay_max, delta)|, delta = FRICTION_DELTA mu g): smooth where A^2 or
B^2 reach 0. The tables are read on a flat road (the load layer g itself, E_GI, as the passes
read it), on the kernels' own nodes.

Interpolation ("smooth", the default): CasADi's B-spline "smooth_linear", the kernels' linear
interpolation with each node's corner rounded over a tenth of its cells: on a fixed line its
speeds are the passes' (IPOPT's objective within 1e-5 of their lap time). The kernels' own
"linear" gives the same on a fixed line, but with the line free it leaves IPOPT without a
converged point: A^2 has a knee in f^2 (where the driven axle's limit takes over from the other
axle's), the optimum sits on it, and the Newton steps jump across the corner (oval/gt, club/gt
and club/formula: 3000 iterations, club/gt ending 3 % slower than its start). "bspline" (cubic
through the same nodes) deviates more from the passes (objective within 0.013 % of their time of
its line on the free problem; on fixed lines it overshoots so that the passes' speeds are
infeasible, and IPOPT ended Infeasible_Problem_Detected on club/gt and club/road), but from
mintime's car lines on the 13 shared tracks x 3 cars its lines were the faster ones in 30 of 39
cases (by up to 0.02 %, "smooth" in 9 by up to 0.03 %, failures aside), in a median 160
iterations against 233; each failed once (smooth: BrandsHatch/gt Infeasible_Problem_Detected;
bspline: IMS/gt, 2911 iterations to a line 0.14 % slower than its start). Past the grids' ends
(f^2 > 1 is beyond the corner limit, which its own constraint excludes; v^2 beyond 1.1 times the
top speed) the tables are extended linearly, so the constraints stay smooth across f^2 = 1 (the
apexes), where the kernels clip (a B-spline is 0 outside its grid).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..kernels import FLAT_ROAD, geometry, road_lengths, road_load, speed_profile
from ..kernels import envelope as layout
from ..vehicle import G

#: CasADi's interpolants the car model's tables may be read with (nlp.run's envelope_interp)
INTERPOLANTS = {"smooth": ("bspline", {"algorithm": "smooth_linear"}),
                "linear": ("linear", {}),
                "bspline": ("bspline", {})}
#: IPOPT's tolerance under the car model: 1e-8 gave the same lines (lap times within 1e-4 s,
#: oval/gt and club x 3 cars) in 7-36 % more iterations, club/formula only to IPOPT's
#: acceptable level
CAR_TOL = 1e-6
#: the tyre roots sqrt(s^2 A^2 + delta^2) are kept above sqrt(FLOOR) delta (A^2 extended far
#: past the corner limit goes below -delta^2)
FLOOR = 1e-2
#: the up-shifts' cost is charged on 0.5 (net + sqrt(net^2 + eps^2)), eps = NET_SMOOTH g, for
#: max(net, 0): at an apex inside a band the tyres give just the drag (net = 0), and max's
#: corner left IPOPT at its iteration limit (club/formula, the line fixed: 3000 iterations;
#: 175 with net >= 0 as an extra variable, which then stalled on the free line); the smooth
#: max charges at most eps / 2 too much there (club/formula with "smooth" tables: eps 0.01 g
#: 153 iterations, 35.0136 s; 0.001 g 203, 35.0121 s; 0.0005 g 234, 35.0120 s)
NET_SMOOTH = 1e-3
#: ay_max is kept above this share of g (the extended table far past the top speed)
AY_FLOOR = 1e-3
#: the grids' extension past their last node, in multiples of their span
EXTEND = (1.0, 2.0, 4.0)


class Road3(NamedTuple):
    """A 3-D road's terms for `car_constraints` as CasADi expressions: the lateral force per
    unit mass at each speed node (signed, w (kappa C + E) + GY, `kernels.passes.demand3`),
    the load the tables are read at there (GN + (KV - kappa S) w, `kernels.envelope.load_at`)
    and gravity along the path at each segment's start and end (GT)."""

    lateral: Any
    load: Any
    gt_a: Any
    gt_b: Any


class Tables(NamedTuple):
    """CasADi interpolants of the envelope on a flat road: ay_max(v^2), A^2(v^2, f^2),
    B^2(v^2, f^2), F(v^2), the up-shift band (None without shift losses) and its T_s, T_b."""

    ay: Any
    a2: Any
    b2: Any
    fe: Any
    band: Any
    ts: float
    tb: float


def _extend(nodes: np.ndarray, values: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid and values with nodes past the last one (EXTEND), values linear in the last
    cell's slope along `axis`: CasADi's B-splines are zero outside their grid."""
    span = nodes[-1] - nodes[0]
    extra = nodes[-1] + span * np.asarray(EXTEND)
    v = np.moveaxis(values, axis, 0)
    slope = (v[-1] - v[-2]) / (nodes[-1] - nodes[-2])
    ext = v[-1][None] + (extra - nodes[-1]).reshape((-1,) + (1,) * (v.ndim - 1)) * slope[None]
    return np.concatenate([nodes, extra]), np.moveaxis(np.concatenate([v, ext]), 0, axis)


def _extend_ends(nodes: np.ndarray, values: np.ndarray, axis: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The grid and values with nodes before the first and past the last one (EXTEND), the
    end values held: the kernels clip the load to its grid (`kernels.envelope._cells3`)."""
    span = nodes[-1] - nodes[0]
    step = span * np.asarray(EXTEND)
    v = np.moveaxis(values, axis, 0)
    k = len(step)
    out = np.concatenate([np.repeat(v[:1], k, axis=0), v, np.repeat(v[-1:], k, axis=0)])
    grid = np.concatenate([nodes[0] - step[::-1], nodes, nodes[-1] + step])
    return grid, np.moveaxis(out, 0, axis)


def envelope_tables(ca: Any, env: np.ndarray, interp: str, layered: bool = False) -> Tables:
    """The envelope's tables as CasADi interpolants of kind `interp` (INTERPOLANTS): on a flat
    road, over v^2 (and f^2) at the load layer g; `layered`, over the load too (its last
    argument, per unit mass: a 3-D road's), held beyond the load grid as the kernels clip."""
    plugin, opts = INTERPOLANTS[interp]
    nv, nf, ng = int(env[layout.E_NV]), int(env[layout.E_NF]), int(env[layout.E_NG])
    gi, ne = int(env[layout.E_GI]), int(env[layout.E_NE])

    def block(field: int, size: int) -> np.ndarray:
        at = int(env[field])
        return np.array(env[at:at + size])

    wn = np.arange(nv) * env[layout.E_DV2]
    fn = np.arange(nf) / (nf - 1.0)
    gn = env[layout.E_GN0] + (np.arange(ng) - gi) * env[layout.E_DGN]
    we = np.arange(ne) * env[layout.E_DVE]
    ay = block(layout.E_AY, ng * nv).reshape(ng, nv)
    a2 = block(layout.E_A2, ng * nv * nf).reshape(ng, nv, nf)
    b2 = block(layout.E_B2, ng * nv * nf).reshape(ng, nv, nf)
    fe = block(layout.E_FE, ne)

    def one(name: str, nodes: np.ndarray, values: np.ndarray) -> Any:
        x, y = _extend(nodes, values, 0)
        return ca.interpolant(name, plugin, [x], y, opts)

    def grid(name: str, values: np.ndarray, f_axis: bool) -> Any:
        """values over (v^2, f^2 where f_axis, load where layered)."""
        axes = []
        x, y = _extend(wn, values, 0)
        axes.append(x)
        if f_axis:
            f, y = _extend(fn, y, 1)
            axes.append(f)
        if layered:
            g, y = _extend_ends(gn, y, y.ndim - 1)
            axes.append(g)
        # CasADi's values run with the first axis fastest (column-major)
        return ca.interpolant(name, plugin, axes, y.ravel(order="F"), opts)

    if layered:  # (v^2, f^2, load): the layers last
        ay_t, a2_t, b2_t = ay.T, np.moveaxis(a2, 0, -1), np.moveaxis(b2, 0, -1)
    else:
        ay_t, a2_t, b2_t = ay[gi], a2[gi], b2[gi]
    ts = float(env[layout.E_TS])
    band = one("shift_band", we, block(layout.E_SB, ne)) if ts > 0.0 else None
    ay_f = one("ay_max", wn, ay_t) if not layered else grid("ay_max", ay_t, False)
    return Tables(ay_f, grid("A2", a2_t, True), grid("B2", b2_t, True), one("F", we, fe), band,
                  ts, float(env[layout.E_TB]))


def _row(ca: Any, f: Any, *args: Any) -> Any:
    """f at each row of the column arguments (CasADi maps a function over the columns)."""
    return f(ca.horzcat(*args).T).T


def _net(ca: Any, tab: Tables, sg: Any, fx: Any, w: Any, kd: float) -> Any:
    """The forward acceleration of the drive force fx at speed^2 w: fx - k_d w less the
    up-shifts' cost in their bands (sg, `kernels.envelope.shift_loss`: net (1 - sg) +
    sg net^2 T_b / (net T_b + T_s fx)), charged on a smooth max(net, 0) (NET_SMOOTH)."""
    net = fx - kd * w
    eps = NET_SMOOTH * G
    pos = 0.5 * (net + ca.sqrt(net * net + eps * eps))
    return net - sg * pos * tab.ts * fx / (pos * tab.tb + tab.ts * fx)


def shift_charges(points: np.ndarray, closed: bool, mu: np.ndarray, kdf: float, kd: float,
                  pm: float, mode: int, env: np.ndarray, road: np.ndarray = FLAT_ROAD
                  ) -> np.ndarray:
    """The share of its shift band's cost the passes charge each vertex's segment on this line
    (`kernels.envelope.shift_charge`: 1 after an up-shift into the band, 0 where the gearbox
    has not shifted, a ramp between), from the forward pass's speeds and gearbox states on
    the road `road` (`kernels.road`)."""
    p = np.ascontiguousarray(points, dtype=np.float64)
    n = p.shape[0]
    k, d, v2, vlim2, fwd = (np.empty(n) for _ in range(5))
    gs = np.empty((4, n))
    geometry(p, closed, k, d)
    d = road_lengths(d, road)
    g_n, k_n, cap2 = road_load(n, kdf, road)
    speed_profile(k, d, mu, g_n, k_n, cap2, kd, pm, mode, v2, vlim2, fwd, gs, env, road)
    return np.array([layout.shift_charge(env, gs[1, i], gs[2, i], fwd[i])[0] for i in range(n)])


def car_constraints(ca: Any, env: np.ndarray, interp: str, w: Any, k2: Any, vert: np.ndarray,
                    sa: np.ndarray, sb: np.ndarray, at_rest: bool, mu_v: np.ndarray, kd: float,
                    alpha: Any, beta: Any, dw: Any, delta: float, charges: np.ndarray,
                    road: Road3 | None = None) -> Any:
    """The car model's constraints (see the module), each <= 0, scaled as the point mass's:
    w the node speeds^2, k2 kappa^2 per vertex, vert each node's vertex, sa and sb each
    segment's start and end node, alpha and beta the traction and braking variables (m/s^2),
    dw each segment's acceleration, delta the norm form's delta in mu g, charges each vertex's
    share of its up-shift band's cost (`shift_charges`); `road`: a 3-D road's terms
    (`Road3`: the lateral force and the load at each node replace w kappa and g, gravity
    along the path adds to each segment's acceleration)."""
    tab = envelope_tables(ca, env, interp, layered=road is not None)
    vn = vert[:int(w.shape[0])]
    s_n = ca.DM(mu_v[vn] / env[layout.E_MU])
    dl2 = ca.DM((delta * mu_v[vn] * G) ** 2)
    mug = ca.DM(mu_v[vn] * G)
    if road is None:
        ay = ca.fmax(_row(ca, tab.ay, w), AY_FLOOR * G)  # ay_max at each speed node
        lat2 = w * w * k2[list(vn)]  # (w kappa)^2
    else:
        ay = ca.fmax(_row(ca, tab.ay, w, road.load), AY_FLOOR * G)
        lat2 = road.lateral * road.lateral
    lim2 = s_n * s_n * ay * ay  # (s ay_max)^2
    f2 = lat2 / lim2
    g_corner = (ca.sqrt(lat2 + dl2) - ca.sqrt(lim2 + dl2)) / mug
    if at_rest:
        g_corner = g_corner[1:]  # the node at rest is no variable
    ia, ib = list(sa), list(sb)
    wa, wb = w[ia], w[ib]
    s_a, s_b = s_n[ia], s_n[ib]
    dla, dlb = dl2[ia], dl2[ib]
    if road is None:
        ta, tb = _row(ca, tab.a2, wa, f2[ia]), _row(ca, tab.b2, wb, f2[ib])
        dwa = dwb = dw
    else:
        ta = _row(ca, tab.a2, wa, f2[ia], road.load[ia])
        tb = _row(ca, tab.b2, wb, f2[ib], road.load[ib])
        dwa, dwb = dw + road.gt_a, dw + road.gt_b
    root_a = ca.sqrt(ca.fmax(s_a * s_a * ta + dla, FLOOR * dla))
    root_b = ca.sqrt(ca.fmax(s_b * s_b * tb + dlb, FLOOR * dlb))
    fe = _row(ca, tab.fe, wa)
    if tab.band is None:
        net_e, net_t = fe - kd * wa, alpha - kd * wa
    else:
        sg = _row(ca, tab.band, wa) * ca.DM(charges[vert[sa]])
        net_e, net_t = _net(ca, tab, sg, fe, wa, kd), _net(ca, tab, sg, alpha, wa, kd)
    g_drive = (dwa - net_e) / G
    g_acc = (dwa - net_t) / G
    g_acc_c = (ca.sqrt(alpha * alpha + dla) - root_a) / mug[ia]
    g_brk = (-dwb - kd * wb - beta) / G
    g_brk_c = (ca.sqrt(beta * beta + dlb) - root_b) / mug[ib]
    return ca.vertcat(g_drive, g_acc, g_acc_c, g_brk, g_brk_c, g_corner)


def traction_start(env: np.ndarray, w: np.ndarray, acc: np.ndarray, kd: float,
                   share: np.ndarray) -> np.ndarray:
    """alpha's start: the least drive force per unit mass whose acceleration (less drag and the
    up-shifts' cost in the share `share`, as the kernels' shift_loss) is acc at speed^2 w (0 where
    none is needed); a bisection, as the cost grows with the force."""
    need = np.maximum(acc + kd * w, 0.0)
    ts, tb = float(env[layout.E_TS]), float(env[layout.E_TB])
    if ts <= 0.0:
        return need
    ne = int(env[layout.E_NE])
    at = int(env[layout.E_SB])
    sg = np.interp(w, np.arange(ne) * env[layout.E_DVE], env[at:at + ne]) * share

    def accel(fx: np.ndarray) -> np.ndarray:
        net = fx - kd * w
        pos = np.maximum(net, 0.0)
        return net - sg * pos * ts * fx / (pos * tb + ts * fx + 1e-12)

    lo, hi = need.copy(), need.copy()
    for _ in range(60):  # an upper end: the loss is below the whole of the net acceleration
        short = accel(hi) < acc
        if not short.any():
            break
        hi = np.where(short, 2.0 * hi + 1.0, hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        ok = accel(mid) >= acc
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    return np.where(sg > 0.0, hi, need)
