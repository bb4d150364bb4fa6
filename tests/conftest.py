"""Shared fixtures: ``ros`` gives a private roscore on a free port (skipped without ROS)."""

from pathlib import Path
from typing import Iterator

import pytest

from pipeline.launcher import HAVE_ROS, RosMaster


@pytest.fixture()
def ros(tmp_path: Path) -> Iterator[RosMaster]:
    if not HAVE_ROS:
        pytest.skip("Debian's ROS 1 (roscore, roslaunch) is not installed")
    master = RosMaster(tmp_path)
    try:
        yield master
    finally:
        master.close()
