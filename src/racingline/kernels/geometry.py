"""A line's discrete geometry (thesis 5.7): segment lengths and the curvature of the circle
through each point and its neighbours."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def segment(p, i, j):
    """|P_j - P_i|."""
    dx = p[j, 0] - p[i, 0]
    dy = p[j, 1] - p[i, 1]
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def kappa(p, h, i, j, dh, di):
    """Signed curvature at P_i of the circle through P_h, P_i, P_j (5.7); dh, di the lengths of
    the segments h-i and i-j."""
    ax = p[i, 0] - p[h, 0]
    ay = p[i, 1] - p[h, 1]
    bx = p[j, 0] - p[i, 0]
    by = p[j, 1] - p[i, 1]
    cx = p[j, 0] - p[h, 0]
    cy = p[j, 1] - p[h, 1]
    den = dh * di * math.sqrt(cx * cx + cy * cy)
    return 2.0 * (ax * by - ay * bx) / den if den > 0.0 else 0.0


@njit(cache=True)
def geometry(p, closed, k, d):
    """Fill signed curvature k (5.7) and segment lengths d for the points p (n, 2).

    d[i] is the segment from point i to i+1 (to point 0 for i = n-1, unused when open); an
    open line's end points have no circle and get k = 0."""
    n = p.shape[0]
    for i in range(n):
        d[i] = segment(p, i, i + 1 if i + 1 < n else 0)
    for i in range(n):
        h = i - 1 if i > 0 else n - 1
        j = i + 1 if i + 1 < n else 0
        k[i] = kappa(p, h, i, j, d[h], d[i])
    if not closed:
        k[0] = 0.0
        k[n - 1] = 0.0
