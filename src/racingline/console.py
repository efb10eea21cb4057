"""The command line's progress bars: tqdm fed by `optimize`'s Progress events.

tqdm lives here, not in racingline.optimize: the optimizers report through a callback, and
whoever calls them (this CLI, a notebook, a test) chooses how to show it.
"""

from __future__ import annotations

from typing import IO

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
