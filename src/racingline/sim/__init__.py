"""The built-in simulator: a dynamic single-track car (`model`), drivers that follow a line
(`driver`: the thesis's and a tracking one), the drive loop (`drive`) and a Gymnasium
environment (`env`)."""

from ..dynamics import Dynamics, dynamics_for
from .drive import COLUMNS, LINE_MARGIN_M, DriveResult, drive, line_margin_m, margin_line

__all__ = ["COLUMNS", "LINE_MARGIN_M", "DriveResult", "Dynamics", "drive", "dynamics_for",
           "line_margin_m", "margin_line"]
