"""The command line's progress bars: tqdm fed by `optimize`'s Progress events.

tqdm lives here, not in racingline.optimize: the optimizers report through a callback, and
whoever calls them (this CLI, a notebook, a test) chooses how to show it.
"""

from __future__ import annotations

from typing import IO, Any, Self

from tqdm import tqdm

from .optimize import Progress


class OptimizeBar:
    """A callable for `optimize(callback=...)`: a bar that counts the method's steps (in its
    unit: sweeps, generations, stages...) and shows the stage, the current value and the
    fraction done where the method knows it; it closes itself at the run's last event."""

    def __init__(self, file: IO[str] | None = None, disable: bool = False) -> None:
        self.file = file
        self.disable = disable
        self.bar: tqdm | None = None

    def __call__(self, event: Progress) -> None:
        if self.bar is None:
            self.bar = tqdm(desc=event.method, unit=f" {event.unit}", leave=False,
                            dynamic_ncols=True, file=self.file, disable=self.disable)
        parts = [event.stage]
        if event.value is not None:
            parts.append(f"{event.value:.6g}")
        if event.fraction is not None:
            parts.append(f"{100.0 * event.fraction:.0f} % done")
        self.bar.set_postfix_str(", ".join(parts), refresh=False)
        self.bar.update(max(0, event.step - self.bar.n))
        if event.done:
            self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def optimize_progress(show: bool) -> OptimizeBar | None:
    """The CLI's callback for `optimize`: a progress bar, or None when `show` is false."""
    return OptimizeBar() if show else None


class _Bar:
    """A tqdm bar that a `with` block closes (the bars below are callbacks of one run)."""

    def __init__(self, **kw: Any) -> None:
        self.bar = tqdm(leave=False, **kw)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.close()


class DriveBar(_Bar):
    """A callable for `sim.drive(callback=...)`: a bar over the laps to drive, with the
    simulated time."""

    def __init__(self, laps: int, disable: bool = False) -> None:
        super().__init__(total=laps, unit="lap", desc="drive", disable=disable)
        self.laps = laps

    def __call__(self, info: dict) -> None:
        self.bar.n = min(info["lap"], self.laps)
        self.bar.set_postfix_str(f"t {info['t_s']:.0f} s")


class FrameBar(_Bar):
    """A callable for `report.drive.write_video(progress=...)`: a bar over the frames (each
    takes ~50 ms, so each is shown)."""

    def __init__(self, disable: bool = False) -> None:
        super().__init__(unit="frame", desc="video", disable=disable)

    def __call__(self, done: int, total: int) -> None:
        self.bar.total, self.bar.n = total, done + 1
        self.bar.refresh()


class TestRaceBar(_Bar):
    """A callable for `torcs.race.race(callback=...)`: a bar over the calibration's test races,
    with each one's grip, springs, best lap and verdict."""

    def __init__(self, disable: bool = False) -> None:
        super().__init__(desc="test laps", unit="race", disable=disable or None)

    def __call__(self, test) -> None:  # a torcs.plan.Test
        best = "-" if test.result.best_lap_s is None else f"{test.result.best_lap_s:.3f} s"
        self.bar.set_postfix_str(f"grip x{test.grip:.3f}, springs x{test.springs:g}: {best}, "
                                 f"{test.why.split(' (')[0]}")
        self.bar.update(1)


class SweepBar(_Bar):
    """A bar over a sweep's cells (racingline.sweep): the cells an earlier run finished count
    as done from the start; called with each finished cell's row, it counts the failures."""

    def __init__(self, total: int, done: int = 0, disable: bool = False) -> None:
        super().__init__(total=total, initial=done, unit="cell", desc="sweep",
                         dynamic_ncols=True, disable=disable)
        self.failed = 0

    def __call__(self, row: dict) -> None:
        self.failed += row["status"] in ("error", "failed")
        self.bar.set_postfix_str(f"{row['track']} / {row['car']}, {self.failed} failed",
                                 refresh=False)
        self.bar.update(1)
