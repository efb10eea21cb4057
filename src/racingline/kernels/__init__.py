"""The lap-time estimate's numba kernels (thesis 2.13-2.17, 3.2, 5.5-5.7): one discretisation
for the whole project. `geometry` gives a line's curvature and segments; `speed_profile` its
speeds under a load per unit mass g_n + k_n v^2 at each vertex (the flat point mass: g_n = g,
k_n = k_df), a speed cap (none: inf) and, on a 3-D road, its orientation's terms (`road`:
banking, slope, vertical curvature; `FLAT_ROAD` for none); `segment_times` its time.
`laptime.lap_time` is the public API on top; the optimizers call the kernels directly,
with their arguments in `KernelArgs`. `envelope` reads the car model's g-g-V tables
(`racingline.envelope`); every pass takes them as its last argument but one (an empty
array for the point mass), and `road` as its last.
"""

from .args import KernelArgs
from .geometry import geometry, kappa, segment
from .passes import (
    accel,
    arrive_state,
    backward_step,
    backward_step3,
    brake,
    copy_state,
    corner_limit2,
    corner_limit3,
    demand3,
    flat_load,
    forward_state,
    forward_step,
    forward_step3,
    get_state,
    grip_t,
    grip_t3,
    lap_time_kernel,
    load3,
    model_top_speed2,
    put_state,
    road_lengths,
    road_load,
    same_state,
    segment_times,
    speed_profile,
    start_state,
    top_speed2,
    vertex_limit2,
    vertex_limit3,
)
from .road import FLAT_ROAD, RD_ROWS

__all__ = ["FLAT_ROAD", "RD_ROWS", "KernelArgs", "accel", "arrive_state", "backward_step",
           "backward_step3", "brake", "copy_state", "corner_limit2", "corner_limit3",
           "demand3", "flat_load", "forward_state", "forward_step", "forward_step3",
           "geometry", "get_state", "grip_t", "grip_t3", "kappa", "lap_time_kernel", "load3",
           "model_top_speed2", "put_state", "road_lengths", "road_load", "same_state",
           "segment", "segment_times", "speed_profile", "start_state", "top_speed2",
           "vertex_limit2", "vertex_limit3"]
