"""A Gymnasium environment: drive the simulator's car around a track (`racingline/Race-v0`).

    import gymnasium as gym
    env = gym.make("racingline:racingline/Race-v0", track="club", car="gt")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

(`import racingline` registers the id too, when Gymnasium is installed, so plain
`gym.make("racingline/Race-v0")` works after it.)

- Action: Box([-1, -1], [1, 1]): throttle (below 0 brakes) and steering (positive left), the
  thesis's inputs (spec 6), held for `action_dt` (10 steps of the 1 ms simulator).
- Observation (float32, 7 + `lookahead` values): speed / 50 m/s, heading error to the track
  (rad), lateral offset from the centre line / its half width there, body side speed vy
  (m/s / 10), yaw rate (rad/s), the steering angle / its limit, the gear / gears, then the
  centre line's curvature (1/m, times 100) at `lookahead` points every `lookahead_step_m`
  ahead.
- Reward: metres of progress along the centre line in the step (negative backwards).
- Terminated when the car's footprint leaves the track (its width; off-track > 0), or it has
  stopped for 5 s; truncated by `max_episode_steps` (the registered default: 6000 steps, 60 s).
- reset(seed, options): starts on the centre line at vertex 0, along it, at `start_speed_mps`;
  `options={"random_start": True}` picks the start vertex with the seeded generator.
- Deterministic: the same seed and actions give the same observations, bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..circuits import resolve_track
from ..errors import InputError
from ..track import Track
from ..vehicle import Vehicle, resolve_vehicle
from . import model
from .driver import line_plan, project
from .model import GEAR, PSI, STEER, VX, VY, R, X, Y


class RaceEnv(gym.Env):
    """The car of `racingline.sim.model` on a closed track; see the module docstring."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, track: str | Track = "club", car: str | Vehicle = "gt", *,
                 action_dt: float = 0.01, sim_dt: float = 0.001, lookahead: int = 10,
                 lookahead_step_m: float = 10.0, start_speed_mps: float = 10.0,
                 aids: bool = True, render_mode: str | None = None) -> None:
        self.track = track if isinstance(track, Track) else resolve_track(track)
        if not self.track.closed:
            raise InputError(f"track '{self.track.name}': the environment needs a closed track")
        self.vehicle = resolve_vehicle(car)
        if not (0.0 < sim_dt <= 0.002) or action_dt < sim_dt:
            raise InputError("sim_dt must be in (0, 0.002] s and action_dt at least sim_dt")
        if lookahead < 0 or lookahead_step_m <= 0 or start_speed_mps < 0:
            raise InputError("lookahead >= 0, lookahead_step_m > 0, start_speed_mps >= 0")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.substeps = max(1, int(round(action_dt / sim_dt)))
        self.sim_dt = sim_dt
        self.lookahead = lookahead
        self.lookahead_step_m = lookahead_step_m
        self.start_speed = start_speed_mps
        self.aids = aids
        self.p, self.gears, self.rpm_t, self.torque_t = model.car_arrays(self.vehicle)
        xy = np.ascontiguousarray(self.track.xy, dtype=np.float64)
        self.pts, self.sl, _v, _a, self.kappa, _h = line_plan(xy, np.ones(len(xy)))
        self.length = float(self.sl[-1])
        seg = np.roll(xy, -1, axis=0) - xy
        self.heading = np.arctan2(seg[:, 1], seg[:, 0])  # of each segment
        self.mu = (np.ones(self.track.n) if self.track.mu_scale is None
                   else np.asarray(self.track.mu_scale, dtype=np.float64))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        high = np.full(7 + lookahead, 1e3, dtype=np.float32)  # generous, finite
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.state = np.zeros(model.N_STATE)
        self._k1, self._k2 = np.empty(6), np.empty(6)
        self.road = model.road_arrays(self.track)  # a 3-D track's road (empty: flat)
        self._rd = np.empty(self.road.shape[0])
        self._idx = 0
        self._s = 0.0
        self._slow = 0.0
        self._trace: list[tuple[float, float]] = []

    # -- helpers -------------------------------------------------------------------------
    def _where(self) -> tuple[int, float, float, float]:
        seg, frac, lat, s = project(self.state[X], self.state[Y], self.pts, self.sl, self._idx)
        self._idx = seg
        return seg, frac, lat, s

    def _observe(self, seg: int, frac: float, lat: float, s: float) -> np.ndarray:
        wl, wr = self._widths(seg, frac)
        half = 0.5 * (wl + wr)
        st = self.state
        course = st[PSI] + math.atan2(st[VY], max(st[VX], 1.0))
        err = (course - self.heading[seg] + math.pi) % (2.0 * math.pi) - math.pi
        ahead = (s + self.lookahead_step_m * np.arange(1, self.lookahead + 1)) % self.length
        kap = np.interp(ahead, self.sl[:-1], self.kappa, period=self.length)
        speed = math.hypot(st[VX], st[VY])
        head = [speed / 50.0, err, lat / half, st[VY] / 10.0, st[R],
                st[STEER] / self.p[model.SMAX], st[GEAR] / len(self.gears)]
        return np.concatenate([head, 100.0 * kap]).astype(np.float32)

    def _widths(self, seg: int, frac: float) -> tuple[float, float]:
        """The track's (left, right) width at fraction frac along segment seg."""
        j = (seg + 1) % self.track.n
        left, right = self.track.width_left_m, self.track.width_right_m
        return (left[seg] + frac * (left[j] - left[seg]),
                right[seg] + frac * (right[j] - right[seg]))

    def _off_track(self, seg: int, frac: float, lat: float) -> float:
        wl, wr = self._widths(seg, frac)
        hw = 0.5 * self.vehicle.width_m
        return max(0.0, lat + hw - wl, -lat + hw - wr)

    # -- the Gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        start = 0
        if options.get("random_start"):
            start = int(self.np_random.integers(self.track.n))
        st = self.state
        st[:] = 0.0
        st[X], st[Y] = self.pts[start]
        st[PSI] = self.heading[start]
        st[VX] = self.start_speed
        st[GEAR] = model.start_gear(self.start_speed, self.p, self.gears)
        self._idx = start
        seg, frac, lat, s = self._where()
        self._s = s
        self._slow = 0.0
        self._trace = [(st[X], st[Y])]
        return self._observe(seg, frac, lat, s), {"s_m": s, "off_track_m": 0.0}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise InputError(f"action must be two finite numbers, got {action!r}")
        throttle, steer = float(np.clip(a[0], -1, 1)), float(np.clip(a[1], -1, 1))
        seg, frac, lat, s = self._where()
        for _ in range(self.substeps):
            j = (seg + 1) % self.track.n
            mu = self.p[model.MU] * (self.mu[seg] + frac * (self.mu[j] - self.mu[seg]))
            if self.road.shape[0] > 0:
                model.road_under(self.road, seg, j, frac, self._rd)
            model.step(self.state, self.p, self.gears, self.rpm_t, self.torque_t, throttle,
                       steer, mu, self.aids, self.sim_dt, self._k1, self._k2, self._rd)
            seg, frac, lat, s = self._where()
        ds = (s - self._s + 0.5 * self.length) % self.length - 0.5 * self.length
        self._s = s
        off = self._off_track(seg, frac, lat)
        speed = math.hypot(self.state[VX], self.state[VY])
        self._slow = self._slow + self.substeps * self.sim_dt if speed < 1.0 else 0.0
        terminated = off > 0.0 or self._slow > 5.0
        self._trace.append((self.state[X], self.state[Y]))
        info = {"s_m": s, "off_track_m": off, "speed_mps": speed, "lateral_m": lat}
        return self._observe(seg, frac, lat, s), float(ds), terminated, False, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(4, 4), dpi=80)
        nrm = self.track.normals
        for side in (self.track.width_left_m, -self.track.width_right_m):
            edge = self.track.xy + side[:, None] * nrm
            ax.plot(*np.vstack([edge, edge[:1]]).T, color="0.3", lw=0.6)
        trace = np.array(self._trace)
        ax.plot(trace[:, 0], trace[:, 1], color="tab:red", lw=1.0)
        ax.set_aspect("equal")
        ax.set_axis_off()
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        return img


def register() -> None:
    """Register `racingline/Race-v0` with Gymnasium (idempotent)."""
    if "racingline/Race-v0" not in gym.registry:
        gym.register(id="racingline/Race-v0", entry_point="racingline.sim.env:RaceEnv",
                     max_episode_steps=6000)


register()
