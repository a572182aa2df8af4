"""PNG figures of per-plane reachability maps, in the manner of the paper's Figure 4.

Geometry (docs/map_format.md): orientation i has yaw g_i, board normal n = (cos g, sin g, 0)
and in-plane horizontal t = (-sin g, cos g, 0) in the map's base frame (iiwa_link_0); node
(i, j, k) is the line d = d_j, z = z_k and holds intervals of s; a point is
p = d n + s t + z e_z.

What is drawn as "reachable" on a plane is what the lookup can grant there: between two
neighbouring heights z_k and z_k+1, the s lying in the stored intervals of both rows (the
in-plane half of the conservative rule "every neighbouring node contains s", without the
lookup margin). A row whose neighbours are empty therefore shows only as its stored segment.

Numbers behind the figures:
- plane area (m^2) = sum over the plane's heights of the stored interval lengths x z spacing
  (each node stands for a band of one z spacing);
- reachable volume of an orientation (m^3) = sum of its plane areas x d spacing. The area
  chart shows the volume because it does not grow with the number of planes, so maps on
  different grids compare; the table prints both.

Every figure is FIGURE_SIZE_IN at FIGURE_DPI (1200 x 900 px), drawn with matplotlib's Agg
canvas (no display, no pyplot state), and holds no timestamp, so the same map gives the same
bytes. Inputs are checked before anything is drawn; a bad one raises ValueError naming the
problem and the valid choices, and the PNG is written atomically (temporary file, rename),
so a failure leaves no file behind.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from hwall_py.description.rig import JOINT_HEIGHTS_M
from hwall_py.maps.mapfile import MapContents, merge_intervals

FIGURE_SIZE_IN = (10.0, 7.5)
FIGURE_DPI = 120  # 1200 x 900 px
PLANE_CMAP = "viridis"
TITLE_WIDTH_CHARS = 120  # an 11 pt title line at 120 dpi holds about 140 characters in 1200 px
# Where the shoulder (joint A2's axis) of the iiwa 7 R800 lies in iiwa_link_0: on the base z
# axis at the height of description A (hwall_py/description/rig.py, JOINT_HEIGHTS_M[1]).
DEFAULT_SHOULDER_M = (0.0, 0.0, float(JOINT_HEIGHTS_M[1]))
ORIENTATION_TOLERANCE_DEG = 1e-3
# Build-setting keys under which the builder records the keep-behind-the-wall margin (m);
# null / false means the rule was off. Looked up in `build` and in its object-valued members.
BEHIND_WALL_KEYS = ("behind_wall_margin_m", "keep_behind_wall_margin_m")


# ---- numbers -------------------------------------------------------------------------------


def _node_lengths(contents: MapContents) -> np.ndarray:
    """Total stored interval length (m) of every node, in node_index order."""
    node_begin = np.asarray(contents.node_begin, dtype=np.int64)
    counts = np.diff(node_begin)
    iv = np.asarray(contents.intervals_m, dtype=np.float64).reshape(-1, 2)
    node_of_interval = np.repeat(np.arange(contents.node_count), counts)
    return np.bincount(node_of_interval, weights=iv[:, 1] - iv[:, 0], minlength=contents.node_count)


def plane_areas_m2(contents: MapContents, orientation: int) -> np.ndarray:
    """Area (m^2) of every plane j of orientation index `orientation`: the sum over its
    heights of the stored interval lengths x z spacing. Shape (d_grid.count,)."""
    _check_orientation_index(contents, orientation)
    lengths = _node_lengths(contents).reshape(contents.orientation_count, contents.d_grid.count, contents.z_grid.count)
    return lengths[orientation].sum(axis=1) * float(contents.z_grid.spacing_m)


def reachable_area_per_orientation_m2(contents: MapContents) -> np.ndarray:
    """Sum over planes of the plane areas (m^2), one value per yaw sample."""
    lengths = _node_lengths(contents).reshape(contents.orientation_count, -1)
    return lengths.sum(axis=1) * float(contents.z_grid.spacing_m)


def reachable_volume_per_orientation_m3(contents: MapContents) -> np.ndarray:
    """Reachable volume (m^3) per yaw sample: the summed plane areas x d spacing."""
    return reachable_area_per_orientation_m2(contents) * float(contents.d_grid.spacing_m)


def _intersect(a: np.ndarray, b: np.ndarray) -> list[tuple[float, float]]:
    """Intersection of two sorted, disjoint interval lists (rows lo, hi); touching ends count."""
    out: list[tuple[float, float]] = []
    p = q = 0
    while p < len(a) and q < len(b):
        lo, hi = max(a[p, 0], b[q, 0]), min(a[p, 1], b[q, 1])
        if lo <= hi:
            out.append((float(lo), float(hi)))
        if a[p, 1] < b[q, 1]:
            p += 1
        else:
            q += 1
    return out


def _plane_rows(contents: MapContents, orientation: int, plane: int) -> list[np.ndarray]:
    """The stored intervals of every height k of plane (orientation, plane)."""
    node_begin = contents.node_begin
    first = (orientation * contents.d_grid.count + plane) * contents.z_grid.count
    return [
        contents.intervals_m[node_begin[first + k] : node_begin[first + k + 1]]
        for k in range(contents.z_grid.count)
    ]


def plane_cells(contents: MapContents, orientation: int, plane: int) -> list[tuple[float, float, float, float]]:
    """The filled region of a plane as rectangles (s_lo, s_hi, z_lo, z_hi), m: between rows
    k and k+1, the s held by both rows' intervals."""
    rows = _plane_rows(contents, orientation, plane)
    z = contents.z_grid.nodes()
    cells = []
    for k in range(len(rows) - 1):
        for lo, hi in _intersect(rows[k], rows[k + 1]):
            cells.append((lo, hi, float(z[k]), float(z[k + 1])))
    return cells


def default_plane_index(contents: MapContents, orientation: int) -> int:
    """The plane with the largest area (lowest index on ties); the middle one if all are empty."""
    areas = plane_areas_m2(contents, orientation)
    if not np.any(areas > 0.0):
        return contents.d_grid.count // 2
    return int(np.argmax(areas))


# ---- input checks --------------------------------------------------------------------------


def _fmt_deg(value: float) -> str:
    text = f"{round(float(value), 3):g}"
    return "0" if text == "-0" else text


def _yaw_choices(contents: MapContents) -> str:
    return ", ".join(_fmt_deg(v) for v in np.degrees(contents.yaw_samples_rad)) + " deg"


def _check_orientation_index(contents: MapContents, orientation: int) -> None:
    if not (isinstance(orientation, (int, np.integer)) and 0 <= orientation < contents.orientation_count):
        raise ValueError(
            f"orientation index {orientation!r} is out of range; valid choices: 0 .. "
            f"{contents.orientation_count - 1} (yaw {_yaw_choices(contents)})"
        )


def orientation_index(contents: MapContents, yaw_deg: float) -> int:
    """Index of the yaw sample equal to yaw_deg (degrees, within ORIENTATION_TOLERANCE_DEG)."""
    yaw = float(yaw_deg)
    if not math.isfinite(yaw):
        raise ValueError(f"orientation {yaw_deg!r} deg is not a finite number; valid choices: {_yaw_choices(contents)}")
    samples = np.degrees(contents.yaw_samples_rad)
    wrapped = (samples - yaw + 180.0) % 360.0 - 180.0  # 180 and -180 are the same wall
    i = int(np.argmin(np.abs(wrapped)))
    if abs(wrapped[i]) > ORIENTATION_TOLERANCE_DEG:
        raise ValueError(
            f"orientation {_fmt_deg(yaw)} deg is not a yaw sample of this map; valid choices: {_yaw_choices(contents)}"
        )
    return i


def check_plane_index(contents: MapContents, plane_index: int) -> int:
    """plane_index as an int if it names a plane of the map, else ValueError with the range."""
    d = contents.d_grid
    if isinstance(plane_index, bool) or not isinstance(plane_index, (int, np.integer)) or not (
        0 <= plane_index < d.count
    ):
        raise ValueError(
            f"plane index {plane_index!r} is out of range; valid choices: 0 .. {d.count - 1} "
            f"(d = {d.origin_m:.3f} .. {d.last():.3f} m, step {d.spacing_m * 1000:g} mm)"
        )
    return int(plane_index)


def _check_out_path(out_path: str | os.PathLike) -> Path:
    path = Path(out_path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"output file '{path}' must end in .png (the figures are PNG)")
    if path.exists() and path.is_dir():
        raise ValueError(f"output file '{path}' is a directory; give a file name ending in .png")
    return path


def behind_wall_label(build: dict) -> str:
    """'behind-wall: 30 mm', 'behind-wall: off' or 'behind-wall: unknown' from build settings."""
    containers = [build] + [build[key] for key in sorted(build) if isinstance(build[key], dict)]
    for container in containers:
        for key in BEHIND_WALL_KEYS:
            if key not in container:
                continue
            value = container[key]
            if value is None or value is False:
                return "behind-wall: off"
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"the map's build setting {key} = {value!r} is not a margin in metres (or null)")
            return f"behind-wall: {value * 1000:g} mm"
    return "behind-wall: unknown"


def roll_label(contents: MapContents) -> str:
    return "roll free" if contents.roll_free else "roll fixed"


# ---- drawing helpers -----------------------------------------------------------------------


def file_label_deg(yaw_deg: float) -> str:
    """'0deg', '-45deg', '2.5deg': the <yaw> part of a figure's file name."""
    return f"{_fmt_deg(yaw_deg)}deg"


def file_label_mm(d_m: float) -> str:
    """'450mm', '-12.5mm': the <d> part of a plane figure's file name."""
    text = f"{round(float(d_m) * 1000.0, 1):g}"
    return ("0" if text == "-0" else text) + "mm"


def _map_title(contents: MapContents, map_name: str | None) -> str:
    robot = f"{contents.robot.robot_name} / {contents.robot.tool_name}"
    return f"{robot} ({map_name})" if map_name else robot


def _title(contents: MapContents, map_name: str | None, what: str) -> str:
    """Three parts, each wrapped to fit 1200 px: the map (robot / tool, file), what is drawn,
    the grid."""
    parts = [_map_title(contents, map_name), what, _grid_text(contents)]
    return "\n".join(line for part in parts for line in textwrap.wrap(part, TITLE_WIDTH_CHARS))


def _grid_text(contents: MapContents) -> str:
    d, z = contents.d_grid, contents.z_grid
    return (
        f"grid: {d.count} planes d = {d.origin_m:.3f} .. {d.last():.3f} m (step {d.spacing_m * 1000:g} mm) x "
        f"{z.count} heights z = {z.origin_m:.3f} .. {z.last():.3f} m (step {z.spacing_m * 1000:g} mm)"
    )


def _new_figure() -> Figure:
    fig = Figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI, layout="constrained")
    return fig


def _save(fig: Figure, path: Path) -> None:
    """Write the PNG atomically: a temporary file next to the target, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format="png", dpi=FIGURE_DPI)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _directions(yaw_rad: float) -> tuple[np.ndarray, np.ndarray]:
    n = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    t = np.array([-math.sin(yaw_rad), math.cos(yaw_rad), 0.0])
    return n, t


def _plane_norm(contents: MapContents, orientation: int) -> Normalize:
    """Colours span the planes that hold intervals (the whole grid if none does), so that the
    colour range is not spent on empty planes."""
    d = contents.d_grid.nodes()
    used = np.flatnonzero(plane_areas_m2(contents, orientation) > 0.0)
    lo, hi = (d[used[0]], d[used[-1]]) if len(used) else (d[0], d[-1])
    return Normalize(vmin=float(lo), vmax=float(max(hi, lo + 1e-9)))


def _plane_colorbar(fig: Figure, ax, norm: Normalize, cmap: str = PLANE_CMAP) -> None:
    mappable = ScalarMappable(norm=norm, cmap=cmap)
    bar = fig.colorbar(mappable, ax=ax, shrink=0.8, pad=0.02)
    bar.set_label("plane distance d (m)")


def _orientation_subtitle(contents: MapContents, i: int) -> str:
    return f"yaw {_fmt_deg(math.degrees(contents.yaw_samples_rad[i]))} deg ({roll_label(contents)})"


# ---- figure 1: all planes of one orientation in 3D ------------------------------------------


def plot_planes_3d(
    contents: MapContents,
    yaw_deg: float,
    out_path: str | os.PathLike,
    *,
    map_name: str | None = None,
    shoulder_m: Sequence[float] = DEFAULT_SHOULDER_M,
) -> Path:
    """All planes of orientation yaw_deg in iiwa_link_0: each plane's reachable region as
    filled rectangles and its stored interval ends as dots, coloured by d; the robot base and
    the shoulder marked. Returns the path written."""
    i = orientation_index(contents, yaw_deg)
    path = _check_out_path(out_path)
    n, t = _directions(float(contents.yaw_samples_rad[i]))
    ez = np.array([0.0, 0.0, 1.0])
    norm = _plane_norm(contents, i)
    colours = colormaps[PLANE_CMAP]

    faces, face_colours, ends, end_colours = [], [], [], []
    d_nodes, z_nodes = contents.d_grid.nodes(), contents.z_grid.nodes()
    for j, d in enumerate(d_nodes):
        colour = colours(norm(d))
        for s_lo, s_hi, z_lo, z_hi in plane_cells(contents, i, j):
            corners = [(s_lo, z_lo), (s_hi, z_lo), (s_hi, z_hi), (s_lo, z_hi)]
            faces.append([d * n + s * t + z * ez for s, z in corners])
            face_colours.append(colour)
        for k, row in enumerate(_plane_rows(contents, i, j)):
            for s in row.reshape(-1):
                ends.append(d * n + float(s) * t + z_nodes[k] * ez)
                end_colours.append(colour)

    fig = _new_figure()
    ax = fig.add_subplot(projection="3d")
    # Draw in zorder (faces, then dots, then the robot) rather than by depth, so the base and
    # the shoulder stay visible behind the translucent planes; faces still depth-sort among
    # themselves inside their one collection.
    ax.computed_zorder = False
    if faces:
        # One collection for every plane, so mplot3d depth-sorts all faces together.
        ax.add_collection3d(Poly3DCollection(faces, facecolors=face_colours, edgecolors="none", alpha=0.25,
                                             zorder=1))
    if ends:
        e = np.array(ends)
        ax.scatter(e[:, 0], e[:, 1], e[:, 2], c=end_colours, s=4, depthshade=False, zorder=2,
                   label="stored interval ends")
    shoulder = np.asarray(shoulder_m, dtype=float).reshape(3)
    ax.plot([0.0, shoulder[0]], [0.0, shoulder[1]], [0.0, shoulder[2]], color="black", lw=3, zorder=5)
    ax.scatter([0.0], [0.0], [0.0], color="black", marker="s", s=60, depthshade=False, zorder=6,
               label="robot base (origin)")
    ax.scatter(*shoulder, color="red", marker="o", s=60, depthshade=False, zorder=6,
               label=f"shoulder (A2 axis, z = {shoulder[2]:.3f} m)")
    ax.quiver(0.0, 0.0, 0.0, *(0.25 * n), color="tab:red", lw=1.5, arrow_length_ratio=0.25, zorder=6)
    ax.text(*(0.3 * n), "n", color="tab:red", zorder=6)

    points = np.concatenate([np.array(ends).reshape(-1, 3), np.zeros((1, 3)), shoulder[None, :]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float(np.max(hi - lo)) / 2.0, 0.1) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    # Look from the user's side of the walls (along +n), turned so the planes are seen obliquely.
    ax.view_init(elev=20.0, azim=math.degrees(float(contents.yaw_samples_rad[i])) - 60.0)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    if not faces and not ends:
        ax.text2D(0.5, 0.5, "no reachable intervals at this orientation", transform=ax.transAxes, ha="center")
    handles, _ = ax.get_legend_handles_labels()
    handles.insert(0, Patch(facecolor=colours(0.5), alpha=0.4, label="reachable region of a plane (filled)"))
    ax.legend(handles=handles, loc="upper left", fontsize=9)
    _plane_colorbar(fig, ax, norm)
    fig.suptitle(
        _title(contents, map_name, f"all planes at {_orientation_subtitle(contents, i)}, in {contents.robot.base_frame}"),
        fontsize=11,
    )
    _save(fig, path)
    return path


# ---- figure 2: the planes' projection on the x-y plane --------------------------------------


def plot_planes_xy(
    contents: MapContents,
    yaw_deg: float,
    out_path: str | os.PathLike,
    *,
    map_name: str | None = None,
    shoulder_m: Sequence[float] = DEFAULT_SHOULDER_M,
) -> Path:
    """The planes of orientation yaw_deg seen from above: each plane's reachable s (the union
    over its heights) as a segment d n + s t, coloured by d. Returns the path written."""
    i = orientation_index(contents, yaw_deg)
    path = _check_out_path(out_path)
    n, t = _directions(float(contents.yaw_samples_rad[i]))
    colours, norm = colormaps[PLANE_CMAP], _plane_norm(contents, i)
    segments, segment_colours = [], []
    for j, d in enumerate(contents.d_grid.nodes()):
        rows = [r for r in _plane_rows(contents, i, j) if len(r)]
        if not rows:
            continue
        for s_lo, s_hi in merge_intervals(np.concatenate(rows)):
            a, b = d * n + s_lo * t, d * n + s_hi * t
            segments.append([(a[0], a[1]), (b[0], b[1])])
            segment_colours.append(colours(norm(d)))

    fig = _new_figure()
    ax = fig.add_subplot()
    if segments:
        ax.add_collection(LineCollection(segments, colors=segment_colours, linewidths=3.0, capstyle="butt"))
    else:
        ax.text(0.5, 0.5, "no reachable intervals at this orientation", transform=ax.transAxes, ha="center")
    shoulder = np.asarray(shoulder_m, dtype=float).reshape(3)
    ax.plot([0.0], [0.0], marker="s", color="black", ms=9, ls="none", label="robot base (origin)")
    ax.plot([shoulder[0]], [shoulder[1]], marker="o", color="red", ms=6, ls="none",
            label=f"shoulder (A2 axis, z = {shoulder[2]:.3f} m)")
    ax.annotate("", xy=(0.25 * n[0], 0.25 * n[1]), xytext=(0.0, 0.0),
                arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.5))
    ax.text(0.29 * n[0], 0.29 * n[1], "n", color="tab:red", ha="center", va="center")
    ax.plot([], [], color=colours(0.5), lw=3, label="reachable s of a plane (all heights)")

    # Equal scales; the data limits grow to fill the axes (the plot uses the figure's width).
    ax.update_datalim(np.array([(0.0, 0.0), (0.3 * n[0], 0.3 * n[1])]))
    ax.margins(0.05)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, color="0.85")
    ax.set_xlabel(f"x in {contents.robot.base_frame} (m)")
    ax.set_ylabel(f"y in {contents.robot.base_frame} (m)")
    ax.legend(loc="best", fontsize=9)
    _plane_colorbar(fig, ax, norm)
    fig.suptitle(
        _title(contents, map_name, f"planes at {_orientation_subtitle(contents, i)}, projected on x-y"),
        fontsize=11,
    )
    _save(fig, path)
    return path


# ---- figure 3: one plane --------------------------------------------------------------------


def plot_plane(
    contents: MapContents,
    yaw_deg: float,
    plane_index: int,
    out_path: str | os.PathLike,
    *,
    map_name: str | None = None,
    shoulder_m: Sequence[float] = DEFAULT_SHOULDER_M,
) -> Path:
    """Plane plane_index of orientation yaw_deg on its own, s horizontal and z vertical: the
    stored intervals per height as segments, the reachable region filled, the node rows
    dotted, and the shoulder projected onto the plane. Returns the path written."""
    i = orientation_index(contents, yaw_deg)
    j = check_plane_index(contents, plane_index)
    path = _check_out_path(out_path)
    yaw = float(contents.yaw_samples_rad[i])
    n, t = _directions(yaw)
    d = contents.d_grid.node(j)
    z_nodes = contents.z_grid.nodes()
    rows = _plane_rows(contents, i, j)
    cells = plane_cells(contents, i, j)
    area = float(plane_areas_m2(contents, i)[j])

    fig = _new_figure()
    ax = fig.add_subplot()
    fill_colour, line_colour = "#a6cee3", "#1f4e99"
    if cells:
        ax.add_collection(PolyCollection(
            [[(a, zl), (b, zl), (b, zh), (a, zh)] for a, b, zl, zh in cells],
            facecolors=fill_colour, edgecolors="none",
        ))
    for z in z_nodes:
        ax.axhline(z, color="0.6", lw=0.6, ls=":", zorder=1)
    segments = [[(lo, z_nodes[k]), (hi, z_nodes[k])] for k, row in enumerate(rows) for lo, hi in row]
    if segments:
        ax.add_collection(LineCollection(segments, colors=line_colour, linewidths=2.5, zorder=3))
        ends = np.array([p for seg in segments for p in seg])
        ax.plot(ends[:, 0], ends[:, 1], ls="none", marker="|", ms=9, mew=1.5, color=line_colour, zorder=4)
    empty = [z for z, row in zip(z_nodes, rows) if len(row) == 0]

    shoulder = np.asarray(shoulder_m, dtype=float).reshape(3)
    shoulder_s, shoulder_off = float(t @ shoulder), float(n @ shoulder) - d
    ax.plot([shoulder_s], [shoulder[2]], marker="o", color="red", ms=7, ls="none", zorder=5,
            label=f"shoulder projected on the plane (n.p - d = {shoulder_off:+.3f} m)")

    handles, labels = ax.get_legend_handles_labels()
    handles = [
        Patch(facecolor=fill_colour, label="reachable: s in both neighbouring rows' intervals"),
        ax.plot([], [], color=line_colour, lw=2.5, marker="|", ms=9, label="stored intervals (one row per height)")[0],
        ax.plot([], [], color="0.6", lw=0.8, ls=":", label=f"grid node rows z_k ({len(empty)} of {len(rows)} empty)")[0],
    ] + handles
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=9)

    # Equal scales; every node row in view; the data limits grow to fill the axes.
    dz = contents.z_grid.spacing_m
    ax.update_datalim(np.array([(shoulder_s, z_nodes[0] - dz), (shoulder_s, z_nodes[-1] + dz)]))
    ax.margins(x=0.05, y=0.0)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("s = t . p, in-plane horizontal (m)")
    ax.set_ylabel(f"z in {contents.robot.base_frame} (m)")
    if not segments:
        ax.text(0.5, 0.5, "no reachable intervals on this plane", transform=ax.transAxes, ha="center")
    fig.suptitle(
        _title(contents, map_name, f"plane {j} of {contents.d_grid.count} (d = {d:.3f} m) at "
               f"{_orientation_subtitle(contents, i)}: area {area:.4f} m^2"),
        fontsize=11,
    )
    _save(fig, path)
    return path


# ---- figure 4: reachable volume per orientation, several maps -------------------------------


@dataclasses.dataclass(frozen=True)
class MapArea:
    """The per-orientation numbers of one map in the area chart."""

    name: str  # e.g. the file name
    label: str  # "name: roll fixed, behind-wall: 30 mm"
    robot: str  # "robot / tool"
    yaw_deg: np.ndarray  # (orientations,)
    area_m2: np.ndarray  # summed plane areas
    volume_m3: np.ndarray  # area x d spacing

    @classmethod
    def of(cls, name: str, contents: MapContents) -> "MapArea":
        area = reachable_area_per_orientation_m2(contents)
        return cls(
            name=name,
            label=f"{name}: {roll_label(contents)}, {behind_wall_label(contents.build_settings)}",
            robot=f"{contents.robot.robot_name} / {contents.robot.tool_name}",
            yaw_deg=np.degrees(contents.yaw_samples_rad),
            area_m2=area,
            volume_m3=area * float(contents.d_grid.spacing_m),
        )


def _all_yaws_deg(areas: Sequence[MapArea]) -> list[float]:
    """Every yaw of the maps, once, sorted; yaws within ORIENTATION_TOLERANCE_DEG are one."""
    yaws: list[float] = []
    for value in sorted(float(y) for a in areas for y in a.yaw_deg):
        if not yaws or value - yaws[-1] > ORIENTATION_TOLERANCE_DEG:
            yaws.append(value)
    return yaws


def _value_at(area: MapArea, yaw: float, values: np.ndarray) -> float | None:
    hit = np.flatnonzero(np.abs(area.yaw_deg - yaw) <= ORIENTATION_TOLERANCE_DEG)
    return float(values[hit[0]]) if len(hit) else None


def area_table_text(areas: Sequence[MapArea]) -> str:
    """The numbers of the area chart as a plain-text table: one row per orientation, an area
    (m^2) and a volume (m^3) column per map ('-' where a map lacks that orientation)."""
    lines = [f"map {m + 1}: {a.label} ({a.robot})" for m, a in enumerate(areas)]
    header = ["yaw (deg)"] + [h for m in range(len(areas)) for h in (f"map {m + 1} area (m^2)", f"map {m + 1} volume (m^3)")]
    body = []
    for yaw in _all_yaws_deg(areas):
        row = [_fmt_deg(yaw)]
        for a in areas:
            area, volume = _value_at(a, yaw, a.area_m2), _value_at(a, yaw, a.volume_m3)
            row += ["-" if area is None else f"{area:.4f}", "-" if volume is None else f"{volume:.5f}"]
        body.append(row)
    total = ["total"] + [v for a in areas for v in (f"{a.area_m2.sum():.4f}", f"{a.volume_m3.sum():.5f}")]
    widths = [max(len(r[c]) for r in [header] + body + [total]) for c in range(len(header))]

    def fmt(row):
        return "  ".join(cell.rjust(w) for cell, w in zip(row, widths))

    rule = "-" * len(fmt(header))
    return "\n".join(lines + ["", fmt(header), rule] + [fmt(r) for r in body] + [rule, fmt(total)])


def plot_area_per_orientation(
    maps: Sequence[tuple[str, MapContents]], out_path: str | os.PathLike
) -> list[MapArea]:
    """Grouped bars of the reachable volume (m^3) per orientation, one bar per map, each
    labelled by its name, roll mode and behind-the-wall margin. maps: (name, contents) pairs.
    Returns the numbers drawn (area_table_text prints them)."""
    if len(maps) == 0:
        raise ValueError("the area chart needs at least one map")
    names = [name for name, _ in maps]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f"map names must differ to label the bars; repeated: {', '.join(duplicates)}")
    path = _check_out_path(out_path)
    areas = [MapArea.of(name, contents) for name, contents in maps]
    yaws = _all_yaws_deg(areas)

    fig = _new_figure()
    ax = fig.add_subplot()
    x = np.arange(len(yaws), dtype=float)
    width = 0.8 / len(areas)
    palette = colormaps["tab10"]
    for m, a in enumerate(areas):
        heights = [_value_at(a, yaw, a.volume_m3) for yaw in yaws]
        xs = [x[q] - 0.4 + width * (m + 0.5) for q, h in enumerate(heights) if h is not None]
        ax.bar(xs, [h for h in heights if h is not None], width=width * 0.95, color=palette(m % 10), label=a.label)
    ax.set_xticks(x, [f"{_fmt_deg(y)}" for y in yaws])
    ax.set_xlabel("orientation: wall yaw g (deg)")
    ax.set_ylabel("reachable volume (m^3) = sum of plane areas x plane spacing")
    ax.grid(True, axis="y", color="0.85")
    ax.set_axisbelow(True)
    fig.legend(loc="outside lower center", fontsize=9, ncols=1 if len(areas) > 2 else len(areas))
    robots = sorted({a.robot for a in areas})
    fig.suptitle(
        "\n".join(
            [f"Reachable volume per orientation, {len(areas)} map{'s' if len(areas) > 1 else ''}, "
             f"{len(yaws)} orientations"]
            + [line for robot in robots for line in textwrap.wrap(robot, TITLE_WIDTH_CHARS)]
        ),
        fontsize=11,
    )
    _save(fig, path)
    return areas
