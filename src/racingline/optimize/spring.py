"""Vamos's racing line: a chain of masses on springs, relaxed by a damped explicit simulation.

After Sam Varner, "Computer-Controlled Cars in Vamos" (the Vamos Automotive Simulator's robot
drivers, vamos.sourceforge.net, section on the racing line): the line is a chain of nodes, one
per track vertex, joined by hinges whose springs try to straighten the chain; each node is a
unit mass that can move only across the track (along the vertex's unit normal N_i), and the
track's edges stop it. The defaults (500 iterations, stiffness 0.5, damping 0.01) are Vamos's.

Update rule, iteration k (vectorised numpy, all nodes at once; o are offsets, v velocities):

    P_i   = R_i + o_i N_i
    b_j   = (P_{j-1} + P_{j+1}) / 2 - P_j                  (the bend at hinge j)
    F_i   = (b_i - (b_{i-1} + b_{i+1}) / 2) . N_i          (hinge i's spring and the reactions
                                                           of hinges i-1, i+1)
    v_i  <- (1 - damping) v_i + stiffness F_i              (unit mass, unit time step)
    o_i  <- clip(o_i + v_i, lo_i, hi_i);  v_i <- 0 where clipped (the edge stops the node)

For evenly spaced points |b_j| = kappa_j d^2 / 2, so each hinge pushes its node with a force
proportional to the local curvature (Vamos's rule) and its two neighbours the other way with
half of it each (a hinge spring's torque acts on both links); F is minus the gradient of the
bending energy sum |P_{j-1} - 2 P_j + P_{j+1}|^2 / 8, projected on the one direction a node can
move. Why not the midpoint pull b_i alone: that is the gradient of the chain's stretch,
sum |P_{j+1} - P_j|^2, so it tightens the chain like a string into the shortest path (which
hugs the inside of every corner and is slow; measured on Spa, slower than the centre line),
not the smooth line the hinges are meant to give. Velocity with damping (heavy-ball dynamics)
moves the chain much faster than plain smoothing; it is stable because stiffness * 4 <
2 (2 - damping) (4: the largest eigenvalue of the bending operator). Where a node hits an edge
its velocity is set to zero (an inelastic stop). Pinned vertices (``problem.pins``) keep their
offset; on an open track the end nodes have no hinge of their own and feel only the reaction
of the hinge next to them.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .curvature import _start, finish_offsets, pinned_bounds
from .result import MethodResult, Progress, ProgressCallback


def run(problem, init: np.ndarray | None = None, *, iterations: int = 500,
        stiffness: float = 0.5, damping: float = 0.01,
        callback: ProgressCallback | None = None) -> MethodResult:
    """Relax the chain from `init` (default the centre line) for `iterations` steps (see the
    module docstring). Returns offsets, value (problem.evaluate), evaluations (0: the method
    needs no objective value), iterations and info max_speed_m (largest |v| at the last step,
    also in the message: how far from rest the chain ended). `callback` gets a Progress after
    each step."""
    if not (isinstance(iterations, (int, np.integer)) and iterations >= 0):
        raise InputError(f"spring: iterations must be an integer >= 0, got {iterations}")
    if not stiffness > 0:
        raise InputError(f"spring: stiffness must be positive, got {stiffness}")
    if not 0 <= damping < 1:
        raise InputError(f"spring: damping must be in [0, 1), got {damping}")
    track = problem.track
    lo, hi, pin_idx, pin_val = pinned_bounds(problem)
    o = finish_offsets(_start(problem, init), lo, hi, pin_idx, pin_val)
    nv = track.normals
    closed = track.closed
    movable = lo < hi  # pins have lo == hi
    if not closed:
        movable[0] = movable[-1] = False
    v = np.zeros_like(o)
    for it in range(1, int(iterations) + 1):
        p = track.points(o)
        bend = (np.roll(p, 1, axis=0) + np.roll(p, -1, axis=0)) / 2.0 - p  # b_j
        if not closed:
            bend[0] = bend[-1] = 0.0  # no hinge at an open chain's ends
        force = bend - (np.roll(bend, 1, axis=0) + np.roll(bend, -1, axis=0)) / 2.0
        if not closed:  # an end node only feels the hinge next to it
            force[0] = -bend[1] / 2.0
            force[-1] = -bend[-2] / 2.0
        f = np.einsum("ij,ij->i", force, nv) * movable
        v = (1.0 - damping) * v + stiffness * f
        new = o + v
        stopped = (new < lo) | (new > hi)
        o = np.clip(new, lo, hi)
        v[stopped] = 0.0
        if callback is not None:
            speed = float(np.abs(v).max())
            callback(Progress("spring", f"step {it}/{iterations}, fastest node (m a step)",
                              speed, it / iterations))
    o = finish_offsets(o, lo, hi, pin_idx, pin_val)
    speed = float(np.abs(v).max())
    return MethodResult(o, problem.evaluate(o), 0, int(iterations),
                        message=f"{iterations} steps, fastest node {speed:.3g} m a step",
                        info={"max_speed_m": speed})
