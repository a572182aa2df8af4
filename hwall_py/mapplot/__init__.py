"""PNG figures of per-plane reachability maps (`hwall map plot`, docs/map_plots.md).

figures: one function per figure (planes in 3D, their x-y projection, one plane, the
reachable volume per orientation of several maps) and the numbers behind them.
cli: `add_arguments(parser)` and `run(args)` for `hwall map plot`.
"""

from hwall_py.mapplot.figures import (
    FIGURE_DPI,
    FIGURE_SIZE_IN,
    MapArea,
    area_table_text,
    behind_wall_label,
    check_plane_index,
    default_plane_index,
    file_label_deg,
    file_label_mm,
    orientation_index,
    plane_areas_m2,
    plane_cells,
    plot_area_per_orientation,
    plot_plane,
    plot_planes_3d,
    plot_planes_xy,
    reachable_area_per_orientation_m2,
    reachable_volume_per_orientation_m3,
)

__all__ = [
    "FIGURE_DPI",
    "FIGURE_SIZE_IN",
    "MapArea",
    "area_table_text",
    "behind_wall_label",
    "check_plane_index",
    "default_plane_index",
    "file_label_deg",
    "file_label_mm",
    "orientation_index",
    "plane_areas_m2",
    "plane_cells",
    "plot_area_per_orientation",
    "plot_plane",
    "plot_planes_3d",
    "plot_planes_xy",
    "reachable_area_per_orientation_m2",
    "reachable_volume_per_orientation_m3",
]
