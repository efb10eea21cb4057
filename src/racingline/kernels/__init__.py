"""The lap-time estimate's numba kernels (thesis 2.13-2.17, 3.2, 5.5-5.7): one discretisation
for the whole project. `geometry` gives a line's curvature and segments; `speed_profile` its
speeds under a load per unit mass g_n + k_n v^2 at each vertex (the flat point mass: g_n = g,
k_n = k_df) and a speed cap (none: inf); `segment_times` its time. `laptime.lap_time` is the
public API on top; the optimizers call the kernels directly, with their arguments in
`KernelArgs`. `envelope` reads the car model's g-g-V tables (`racingline.envelope`); every
pass takes them as its last argument, an empty array for the point mass.
"""

from .args import KernelArgs
from .geometry import geometry, kappa, segment
from .passes import (
    accel,
    arrive_state,
    backward_step,
    brake,
    copy_state,
    corner_limit2,
    flat_load,
    forward_state,
    forward_step,
    get_state,
    grip_t,
    lap_time_kernel,
    model_top_speed2,
    put_state,
    same_state,
    segment_times,
    speed_profile,
    start_state,
    top_speed2,
    vertex_limit2,
)

__all__ = ["KernelArgs", "accel", "arrive_state", "backward_step", "brake", "copy_state",
           "corner_limit2", "flat_load", "forward_state", "forward_step", "geometry",
           "get_state", "grip_t", "kappa", "lap_time_kernel", "model_top_speed2", "put_state",
           "same_state", "segment", "segment_times", "speed_profile", "start_state",
           "top_speed2", "vertex_limit2"]
