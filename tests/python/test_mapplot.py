"""Tests of `hwall map plot` (hwall_py/mapplot): the numbers behind the figures against the
analytic slices of balls, the figure files (valid PNGs of the documented size, the same bytes
twice), and bad inputs (a clear ValueError naming the valid choices, nothing written)."""

from __future__ import annotations

import argparse
import math
import struct

import numpy as np
import pytest

from hwall_py.maps import Grid1D, MapContents, RobotIdentity, ball_chord, sphere_map, write_map
from hwall_py.maps.mapfile import NO_URDF_SHA256, canonical_json
from hwall_py.mapplot import cli, figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXPECTED_PX = (
    round(figures.FIGURE_SIZE_IN[0] * figures.FIGURE_DPI),
    round(figures.FIGURE_SIZE_IN[1] * figures.FIGURE_DPI),
)
YAWS_DEG = (-30.0, 0.0, 45.0)


def png_size(path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk; fails on anything that is not a PNG."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    assert data[-8:-4] == b"IEND", f"{path} is truncated"
    return struct.unpack(">II", data[16:24])


def small_ball_map(roll_free: bool = True, build_settings: dict | None = None) -> MapContents:
    m = sphere_map(
        center_m=(0.1, -0.05, 0.34),
        radius_m=0.5,
        yaw_samples_rad=np.radians(YAWS_DEG),
        d_grid=Grid1D(0.1, 0.1, 6),
        z_grid=Grid1D(-0.2, 0.1, 12),
        roll_free=roll_free,
    )
    if build_settings is not None:
        m.build_settings_json = canonical_json(build_settings)
    return m


def hand_map(rows_per_node: list) -> MapContents:
    """One yaw (0), 2 planes, len(rows_per_node) // 2 heights; rows_per_node in node order."""
    z_count = len(rows_per_node) // 2
    m = MapContents.empty(
        RobotIdentity("test_robot", "test_tool", NO_URDF_SHA256, "iiwa_link_0", "panel"),
        [0.0],
        Grid1D(0.5, 0.1, 2),
        Grid1D(0.0, 0.1, z_count),
        roll_free=False,
    )
    m.set_all_intervals([np.array(r, dtype=float).reshape(-1, 2) for r in rows_per_node])
    return m


# ---- the numbers --------------------------------------------------------------------------


def test_plane_areas_equal_the_chord_sums_of_a_ball():
    m = small_ball_map()
    for i, yaw in enumerate(np.radians(YAWS_DEG)):
        expected = []
        for d in m.d_grid.nodes():
            chords = [ball_chord((0.1, -0.05, 0.34), 0.5, yaw, d, z) for z in m.z_grid.nodes()]
            expected.append(sum(hi - lo for lo, hi in filter(None, chords)) * m.z_grid.spacing_m)
        np.testing.assert_allclose(figures.plane_areas_m2(m, i), expected, rtol=0, atol=1e-12)
        assert figures.reachable_area_per_orientation_m2(m)[i] == pytest.approx(sum(expected), abs=1e-12)


def test_area_and_volume_per_orientation_match_the_analytic_ball():
    """On a fine grid the summed node lengths x spacing converge to the disc areas
    pi (r^2 - (d - n.c)^2) of the ball's slices, and their sum x d spacing to its volume."""
    center, radius = np.array([0.15, 0.1, 0.3]), 0.4
    yaws = np.radians([-45.0, 0.0, 20.0])
    d_grid, z_grid = Grid1D(-0.5, 0.01, 111), Grid1D(-0.2, 0.001, 1001)
    m = sphere_map(center, radius, yaws, d_grid, z_grid)
    for i, yaw in enumerate(yaws):
        n_dot_c = math.cos(yaw) * center[0] + math.sin(yaw) * center[1]
        discs = np.pi * np.clip(radius**2 - (d_grid.nodes() - n_dot_c) ** 2, 0.0, None)
        areas = figures.plane_areas_m2(m, i)
        big = discs > 0.05
        np.testing.assert_allclose(areas[big], discs[big], rtol=2e-3)
        np.testing.assert_allclose(areas[~big], discs[~big], atol=2e-3)
        assert figures.reachable_area_per_orientation_m2(m)[i] == pytest.approx(discs.sum(), rel=1e-3)
    ball_volume = 4.0 / 3.0 * np.pi * radius**3
    np.testing.assert_allclose(figures.reachable_volume_per_orientation_m3(m), ball_volume, rtol=2e-3)


def test_two_interval_lines_count_both_intervals():
    """Two disjoint balls side by side: lines crossing both hold two intervals, and the map's
    area is the sum of the two single-ball maps' areas."""
    args = dict(yaw_samples_rad=np.radians([0.0, 30.0]), d_grid=Grid1D(0.2, 0.05, 12), z_grid=Grid1D(0.1, 0.02, 30))
    a, b = ((0.5, -0.35, 0.4), 0.2), ((0.5, 0.35, 0.45), 0.25)
    both = sphere_map(a[0], a[1], second_center_m=b[0], second_radius_m=b[1], **args)
    assert np.diff(both.node_begin.astype(int)).max() == 2
    single = figures.reachable_area_per_orientation_m2(sphere_map(*a, **args)) + \
        figures.reachable_area_per_orientation_m2(sphere_map(*b, **args))
    np.testing.assert_allclose(figures.reachable_area_per_orientation_m2(both), single, rtol=1e-12)


def test_plane_cells_hold_the_s_common_to_neighbouring_rows():
    m = hand_map([
        [[0.0, 1.0]], [[0.5, 2.0]], [[-1.0, 0.6], [0.8, 1.5]], [],  # plane 0: z = 0, 0.1, 0.2, 0.3
        [[0.0, 1.0]], [], [[0.0, 1.0]], [[1.0, 2.0]],              # plane 1
    ])
    np.testing.assert_allclose(figures.plane_cells(m, 0, 0), [
        (0.5, 1.0, 0.0, 0.1),
        (0.5, 0.6, 0.1, 0.2),
        (0.8, 1.5, 0.1, 0.2),
    ])
    # Empty rows cut the region; intervals that only touch leave a single line s = 1.
    np.testing.assert_allclose(figures.plane_cells(m, 0, 1), [(1.0, 1.0, 0.2, 0.3)])
    assert figures.default_plane_index(m, 0) == 0  # 0.5 + 1.5 + 1.6 = 4.8 m vs 3 m of stored length


def test_behind_wall_label_reads_the_build_settings():
    assert figures.behind_wall_label({}) == "behind-wall: unknown"
    assert figures.behind_wall_label({"seed": 1}) == "behind-wall: unknown"
    assert figures.behind_wall_label({"behind_wall_margin_m": None}) == "behind-wall: off"
    assert figures.behind_wall_label({"behind_wall_margin_m": 0.03}) == "behind-wall: 30 mm"
    assert figures.behind_wall_label({"options": {"behind_wall_margin_m": 0.0}}) == "behind-wall: 0 mm"
    with pytest.raises(ValueError, match="behind_wall_margin_m = 'yes' is not a margin"):
        figures.behind_wall_label({"behind_wall_margin_m": "yes"})


def test_area_table_lists_every_orientation_of_every_map():
    fixed = small_ball_map(roll_free=False, build_settings={"behind_wall_margin_m": 0.02})
    other = sphere_map((0.1, 0.0, 0.3), 0.4, np.radians([0.0, 10.0]), Grid1D(0.1, 0.1, 5), Grid1D(-0.1, 0.1, 8))
    areas = [figures.MapArea.of("fixed.hwmap", fixed), figures.MapArea.of("other.hwmap", other)]
    text = figures.area_table_text(areas)
    assert "map 1: fixed.hwmap: roll fixed, behind-wall: 20 mm (synthetic / synthetic_ball)" in text
    assert "map 2: other.hwmap: roll free, behind-wall: unknown" in text
    rows = {parts[0]: parts[1:] for parts in map(str.split, text.splitlines()) if parts and parts[0] in
            {"-30", "0", "10", "45", "total"}}
    assert set(rows) >= {"-30", "0", "10", "45", "total"}
    assert rows["10"][:2] == ["-", "-"]  # the first map has no 10 deg sample
    assert rows["-30"][2:] == ["-", "-"]
    v0 = figures.reachable_volume_per_orientation_m3(other)[0]
    assert float(rows["0"][3]) == pytest.approx(v0, abs=1e-5)
    assert float(rows["total"][0]) == pytest.approx(figures.reachable_area_per_orientation_m2(fixed).sum(), abs=1e-4)


# ---- the figures --------------------------------------------------------------------------


def test_every_figure_is_a_png_of_the_documented_size_and_the_same_bytes_twice(tmp_path):
    m = small_ball_map()
    written = [
        figures.plot_planes_3d(m, 0.0, tmp_path / "planes_3d_0deg.png", map_name="ball"),
        figures.plot_planes_xy(m, -30.0, tmp_path / "planes_xy_-30deg.png", map_name="ball"),
        figures.plot_plane(m, 45.0, 2, tmp_path / "plane_45deg_300mm.png", map_name="ball"),
    ]
    areas = figures.plot_area_per_orientation([("a", m), ("b", small_ball_map(False))], tmp_path / "area.png")
    written.append(tmp_path / "area.png")
    np.testing.assert_array_equal(areas[0].volume_m3, figures.reachable_volume_per_orientation_m3(m))
    for path in written:
        assert png_size(path) == EXPECTED_PX, path
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)  # no temporary left
    again = tmp_path / "again.png"
    figures.plot_plane(m, 45.0, 2, again, map_name="ball")
    assert again.read_bytes() == (tmp_path / "plane_45deg_300mm.png").read_bytes()


def test_an_orientation_without_reachable_intervals_still_draws(tmp_path):
    m = hand_map([[], [], [], []])
    for draw in (figures.plot_planes_3d, figures.plot_planes_xy):
        assert png_size(draw(m, 0.0, tmp_path / f"{draw.__name__}.png")) == EXPECTED_PX
    assert png_size(figures.plot_plane(m, 0.0, 1, tmp_path / "plane.png")) == EXPECTED_PX


@pytest.mark.parametrize(
    "draw, message",
    [
        (lambda m, p: figures.plot_planes_3d(m, 10.0, p), r"orientation 10 deg is not a yaw sample.*valid choices: -30, 0, 45 deg"),
        (lambda m, p: figures.plot_planes_xy(m, float("nan"), p), r"not a finite number; valid choices: -30, 0, 45 deg"),
        (lambda m, p: figures.plot_plane(m, 44.0, 0, p), r"orientation 44 deg is not a yaw sample.*valid choices"),
        (lambda m, p: figures.plot_plane(m, 0.0, 6, p), r"plane index 6 is out of range; valid choices: 0 \.\. 5"),
        (lambda m, p: figures.plot_plane(m, 0.0, -1, p), r"plane index -1 is out of range; valid choices: 0 \.\. 5"),
        (lambda m, p: figures.plot_plane(m, 0.0, True, p), r"plane index True is out of range"),
        (lambda m, p: figures.plot_plane(m, 0.0, 1, p.with_suffix(".jpg")), r"must end in \.png"),
        (lambda m, p: figures.plot_area_per_orientation([], p), r"at least one map"),
        (lambda m, p: figures.plot_area_per_orientation([("a", m), ("a", m)], p), r"repeated: a"),
    ],
)
def test_bad_input_raises_a_clear_error_and_writes_nothing(tmp_path, draw, message):
    out = tmp_path / "out" / "figure.png"
    with pytest.raises(ValueError, match=message):
        draw(small_ball_map(), out)
    assert not (tmp_path / "out").exists()


def test_a_failure_while_saving_leaves_no_file(tmp_path, monkeypatch):
    def broken_savefig(self, *args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(figures.Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        figures.plot_planes_xy(small_ball_map(), 0.0, tmp_path / "planes_xy_0deg.png")
    assert list(tmp_path.iterdir()) == []


# ---- the command --------------------------------------------------------------------------


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="hwall map plot")
    cli.add_arguments(parser)
    return parser.parse_args(argv)


def test_plot_command_writes_every_figure_and_prints_the_table(tmp_path, capsys):
    fixed, free = tmp_path / "fixed.hwmap", tmp_path / "free.hwmap"
    write_map(fixed, small_ball_map(False, {"behind_wall_margin_m": 0.03}))
    write_map(free, small_ball_map(True, {"behind_wall_margin_m": None}))
    out = tmp_path / "figs"
    assert cli.run(parse([str(fixed), str(free), "--out-dir", str(out), "--orientation-deg", "45"])) == 0
    m = small_ball_map()
    j = figures.default_plane_index(m, 2)
    d_label = figures.file_label_mm(m.d_grid.node(j))
    per_map = {"planes_3d_45deg.png", "planes_xy_45deg.png", f"plane_45deg_{d_label}.png"}
    assert {p.name for p in (out / "fixed").iterdir()} == per_map
    assert {p.name for p in (out / "free").iterdir()} == per_map
    assert {p.name for p in out.iterdir()} == {"fixed", "free", "area_per_orientation.png"}
    for path in out.rglob("*.png"):
        assert png_size(path) == EXPECTED_PX
    table = capsys.readouterr().out
    assert "fixed.hwmap: roll fixed, behind-wall: 30 mm" in table
    assert "free.hwmap: roll free, behind-wall: off" in table
    area = figures.reachable_area_per_orientation_m2(m)
    assert f"{area[1]:.4f}" in table and f"{area[1] * m.d_grid.spacing_m:.5f}" in table


def test_plot_command_with_one_map_writes_into_the_out_dir(tmp_path):
    path = tmp_path / "ball.hwmap"
    write_map(path, small_ball_map())
    out = tmp_path / "figs"
    assert cli.run(parse([str(path), "--out-dir", str(out), "--plane-index", "0"])) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"area_per_orientation.png"} | {
        f"{kind}_{y}.png" for kind in ("planes_3d", "planes_xy") for y in ("-30deg", "0deg", "45deg")
    } | {f"plane_{y}_100mm.png" for y in ("-30deg", "0deg", "45deg")}


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--orientation-deg", "15"], r"map '.*a\.hwmap': orientation 15 deg is not a yaw sample.*valid choices: -30, 0, 45 deg"),
        (["--plane-index", "6"], r"map '.*a\.hwmap': plane index 6 is out of range; valid choices: 0 \.\. 5"),
    ],
)
def test_plot_command_checks_every_map_before_writing(tmp_path, extra, message):
    a, b = tmp_path / "a.hwmap", tmp_path / "b.hwmap"
    write_map(a, small_ball_map())
    write_map(b, sphere_map((0.1, 0.0, 0.3), 0.4, np.radians([0.0, 15.0, 30.0]), Grid1D(0.1, 0.1, 8), Grid1D(-0.1, 0.1, 8)))
    out = tmp_path / "figs"
    with pytest.raises(ValueError, match=message):
        cli.run(parse([str(b), str(a), "--out-dir", str(out)] + extra))
    assert not out.exists()


def test_plot_command_refuses_unreadable_maps_and_clashing_names(tmp_path):
    good = tmp_path / "good.hwmap"
    write_map(good, small_ball_map())
    broken = tmp_path / "broken.hwmap"
    broken.write_bytes(good.read_bytes()[:-1])
    out = tmp_path / "figs"
    with pytest.raises(ValueError, match=r"broken\.hwmap.*truncated|broken\.hwmap.*shorter"):
        cli.run(parse([str(good), str(broken), "--out-dir", str(out)]))
    with pytest.raises(ValueError, match="no such file"):
        cli.run(parse([str(tmp_path / "missing.hwmap"), "--out-dir", str(out)]))
    (tmp_path / "sub").mkdir()
    write_map(tmp_path / "sub" / "good.hwmap", small_ball_map())
    with pytest.raises(ValueError, match="same file name.*good"):
        cli.run(parse([str(good), str(tmp_path / "sub" / "good.hwmap"), "--out-dir", str(out)]))
    assert not out.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        cli.run(parse([str(good), "--out-dir", str(tmp_path / "file")]))
