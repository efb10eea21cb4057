"""What the TORCS tests need, checked in one place: the game and its data for the tests that
read a car's or a track's files, and for those that race, what racingline's robot is built
from (plib's headers, make and a C++ compiler, the robot headers `racingline torcs setup`
downloads). A missing piece skips the test with its reason, except under CI (CI=true), where
it fails the test instead: CI installs everything (.ci/run), so a missing piece there is a bug.
"""

from __future__ import annotations

import os

import pytest

from racingline.torcs import install


def under_ci() -> bool:
    """Whether the tests run under CI (the environment variable CI is "true")."""
    return os.environ.get("CI") == "true"


def missing(build: bool) -> str | None:
    """What is missing for the tests (`install.missing_dependency`; with `build`, also the
    robot headers, which the tests do not download), or None."""
    problem = install.missing_dependency(build)
    if problem is None and build and not install.headers_ready(install.cache_dir()):
        problem = (f"TORCS's robot headers are not in {install.cache_dir() / 'include'}; "
                   "fetch them with: racingline torcs setup")
    return problem


def need_torcs(build: bool = True) -> None:
    """Go on where nothing is `missing`; else skip with the reason, or fail under CI."""
    problem = missing(build)
    if problem is None:
        return
    if under_ci():
        pytest.fail(f"{problem} (under CI everything is installed: .ci/run)")
    pytest.skip(problem)


def set_up_torcs() -> install.Torcs:
    """TORCS set up for racing (`install.setup`: the robot built) where `need_torcs` lets the
    test go on: a build that fails with everything there is an error, not a skip."""
    need_torcs(build=True)
    return install.setup(progress=False)
