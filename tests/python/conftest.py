"""Shared pytest fixtures: small synthetic maps with exactly known intervals.

two_ball_map: the exact per-plane slices of two overlapping balls, so that some lines hold
two intervals, some one merged interval, some none. Its parameters: the two_balls fixture.
two_ball_map_path: the same map written to a .hwmap file in tmp_path.
"""

from __future__ import annotations

import numpy as np
import pytest

from hwall_py.maps import Grid1D, MapContents, sphere_map, write_map

TWO_BALLS = {
    "center_m": (0.55, -0.05, 0.40),
    "radius_m": 0.30,
    "second_center_m": (0.50, 0.40, 0.45),
    "second_radius_m": 0.22,
    "yaw_samples_rad": tuple(np.radians([-45.0, -15.0, 0.0, 30.0])),
    "d_grid": Grid1D(0.20, 0.05, 15),
    "z_grid": Grid1D(0.05, 0.05, 15),
}


@pytest.fixture
def two_balls() -> dict:
    """The parameters of two_ball_map."""
    return dict(TWO_BALLS)


@pytest.fixture
def two_ball_map() -> MapContents:
    return sphere_map(
        TWO_BALLS["center_m"],
        TWO_BALLS["radius_m"],
        TWO_BALLS["yaw_samples_rad"],
        TWO_BALLS["d_grid"],
        TWO_BALLS["z_grid"],
        second_center_m=TWO_BALLS["second_center_m"],
        second_radius_m=TWO_BALLS["second_radius_m"],
        lookup_margin_m=0.002,
    )


@pytest.fixture
def two_ball_map_path(tmp_path, two_ball_map):
    """two_ball_map written to a .hwmap file in the test's tmp_path."""
    path = tmp_path / "two_balls.hwmap"
    write_map(path, two_ball_map)
    return path
