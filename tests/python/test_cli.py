"""The `hwall` command line and the demo: exit codes, what they print, and bad input
answered with a message instead of a traceback."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("hwall_py._core", reason="hwall_py._core is built by `make build`")

from hwall_py import cli, demo  # noqa: E402
from hwall_py.maps import write_map  # noqa: E402
from hwall_py.maps.synthetic import demo_sphere_map  # noqa: E402


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hwall_py.cli", *args], capture_output=True, text=True,
                          timeout=120)


def test_map_query_inside_the_ball_prints_reachable_and_exits_0(two_ball_map_path, two_balls, capsys):
    c = two_balls["center_m"]
    code = cli.main(["map", "query", str(two_ball_map_path), "--yaw-deg", "5", str(c[0]), str(c[1]), str(c[2])])
    out = capsys.readouterr().out
    assert code == 0
    assert "status: REACHABLE" in out
    assert "sample_index: 2" in out  # 5 deg snaps to the 0 deg sample
    redirection = float(next(line for line in out.splitlines() if line.startswith("redirection_rad")).split()[1])
    assert redirection == pytest.approx(math.radians(-5.0), abs=1e-12)


def test_map_query_outside_exits_3(two_ball_map_path, capsys):
    code = cli.main(["map", "query", str(two_ball_map_path), "--yaw-deg", "0", "3.0", "0", "0.4"])
    assert code == 3
    assert "status: OUTSIDE_GRID" in capsys.readouterr().out


def test_map_info_describes_the_map(two_ball_map_path, capsys):
    assert cli.main(["map", "info", str(two_ball_map_path)]) == 0
    out = capsys.readouterr().out
    assert "4 yaw samples" in out and "d grid: 15 nodes" in out


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_bad_map_file_gives_a_message_not_a_traceback(tmp_path, two_ball_map_path, damage):
    path = tmp_path / "bad.hwmap"
    if damage == "corrupt":
        data = bytearray(two_ball_map_path.read_bytes())
        data[len(data) // 2] ^= 0x55
        path.write_bytes(bytes(data))
    for command in (["map", "info", str(path)], ["map", "query", str(path), "--yaw-deg", "0", "0.5", "0", "0.4"]):
        run = run_cli(*command)
        assert run.returncode == 2, run.stderr
        assert "Traceback" not in run.stderr
        assert str(path) in run.stderr
        assert ("checksum" if damage == "corrupt" else "no such file") in run.stderr


def test_urdf_subcommand_forwards_to_the_generator(tmp_path):
    out = tmp_path / "rig.urdf"
    run = run_cli("urdf", "--board-size", "0.5x0.4x0.006", "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert 'size="0.5 0.4 0.006"' in out.read_text() or "0.5 0.4 0.006" in out.read_text()


def test_demo_tours_rig_and_map(tmp_path, capsys):
    map_path = tmp_path / "ball.hwmap"
    write_map(map_path, demo_sphere_map())
    assert demo.main(["--tour", "--map", str(map_path), "--report-dir", str(tmp_path / "report")]) == 0
    out = capsys.readouterr().out
    assert "flange (iiwa_link_ee) at q = 0: 1.2660 m above iiwa_link_0" in out
    assert "wall turned 20 deg (snaps to 15)" in out
    assert "INVALID_INPUT" in out
    summary = (tmp_path / "report" / "summary.txt").read_text()
    assert "== batch" in summary and "== rig" in summary
    # The printed volume is the ball's chords at the grid nodes times the spacings: computed
    # here from the ball itself (centre, radius), not from the map.
    volume_line = next(line for line in out.splitlines() if "yaw   +0.0 deg" in line)
    volume = float(volume_line.split("volume")[1].split()[0])
    contents = demo_sphere_map()
    d, z = np.meshgrid(contents.d_grid.nodes(), contents.z_grid.nodes(), indexing="ij")
    half_chord_sq = 0.8**2 - d**2 - (z - 0.34) ** 2  # yaw 0: d = x, ball centre (0, 0, 0.34)
    chords = 2.0 * np.sqrt(np.clip(half_chord_sq, 0.0, None))
    expected = chords.sum() * contents.d_grid.spacing_m * contents.z_grid.spacing_m
    assert volume == pytest.approx(expected, abs=1e-3)


def test_demo_without_a_map_says_how_to_build_one(tmp_path, capsys):
    assert demo.main(["--map", str(tmp_path / "none.hwmap"), "--report-dir", str(tmp_path)]) == 2
    assert "hwall map build" in capsys.readouterr().err
