"""The map slice of the active target's plane, for the viewer: hwall_py.viz.map_slice (the
same contract RViz draws), recomputed only when the target changes (its id, kind or yaw
sample), live and in replay alike."""

from __future__ import annotations

import numpy as np

from hwall_py.viz.map_slice import plane_slice


class TargetSlicer:
    def __init__(self, reachability_map):
        self.map = reachability_map
        self._key = None
        self._points = None

    def points_for(self, kind: int, target_id: int, wall_yaw_rad: float, p_BaseContact_m):
        """The reachable points (N, 3, base frame) of the target's plane; None for no target
        (kind 0) or a contact point that is not finite."""
        if kind == 0 or not np.all(np.isfinite(p_BaseContact_m)) or not np.isfinite(wall_yaw_rad):
            self._key, self._points = None, None
            return None
        key = (int(kind), int(target_id), int(self.map.snap(float(wall_yaw_rad)).sample_index),
               round(float(np.dot(p_BaseContact_m, [np.cos(wall_yaw_rad), np.sin(wall_yaw_rad), 0.0])), 3))
        if key != self._key:
            self._key = key
            self._points = plane_slice(self.map, wall_yaw_rad, p_BaseContact_m).reachable_points_m
        return self._points

    @property
    def key(self):
        return self._key


__all__ = ["TargetSlicer"]
