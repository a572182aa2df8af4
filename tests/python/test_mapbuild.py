"""The map builder (hwall_py.mapbuild) on small grids, checked against things it does not use:

- an inverse-kinematics solver written here on Pinocchio (damped least squares from many
  random starts), which must reach points just inside every stored interval end and the
  middle of every interval, and must not reach points 1 cm outside an end or inside a gap;
- the analytic ring of the iiwa's geometry, written from the reference numbers (shoulder
  0.3405 m up, upper arm and forearm 0.3995 m, wrist centre 0.259 m behind the panel):
  every interval lies within it;
- the mirror symmetry of the straight-ahead wall (yaw 0): s -> -s maps the map onto itself.

Also: determinism (same seed, same bytes, whatever the number of processes), each kind of
bad input (clear error, no file), the atomic write (no file after Ctrl-C or a failure mid-
build, an existing file untouched), keep-behind-the-wall, and the default grid.
"""

from __future__ import annotations

import math
import os
import platform

import numpy as np
import pytest

from hwall_py.description import DEFAULT_URDF_PATH, RigParams, generate_urdf
from hwall_py.maps import Grid1D, encode_map, read_map
from hwall_py.mapbuild import BuildError, BuildSettings, build_map
from hwall_py.mapbuild import grid as grids
from hwall_py.mapbuild.kinematics import ArmModel

pin = pytest.importorskip("pinocchio")

URDF = str(DEFAULT_URDF_PATH)

# Reference geometry of the iiwa 7 R800 rig (docs/robot_description.md and the reference table).
SHOULDER_Z_M = 0.3405
UPPER_ARM_M = 0.74 - 0.3405
FOREARM_M = 1.1395 - 0.74
WRIST_BEHIND_PANEL_M = (1.266 - 1.1395) + 0.1275 + 0.005
R_MAX_M = UPPER_ARM_M + FOREARM_M
R_MIN_M = math.sqrt(UPPER_ARM_M**2 + FOREARM_M**2 + 2 * UPPER_ARM_M * FOREARM_M * math.cos(math.radians(120)))

# A small grid that crosses the shoulder (lines with a hole), the far reach, and a low plane
# behind the robot where the base joint's limit opens gaps.
SMALL_D = Grid1D(-0.29, 0.25, 6)  # -0.29, -0.04, 0.21, 0.46, 0.71, 0.96
SMALL_Z = Grid1D(0.04, 0.3, 4)  # 0.04, 0.34, 0.64, 0.94


def small_settings(**kw) -> BuildSettings:
    # The kinematic stage alone (collision=None): these tests compare the ends with IK on the
    # joint limits; the collision filter has its own tests (test_mapbuild_collision.py).
    base = dict(urdf_path=URDF, yaw_samples_deg=(0.0, 20.0), d_grid=SMALL_D, z_grid=SMALL_Z, jobs=1, reproducible=True,
                collision=None)
    base.update(kw)
    return BuildSettings(**base)


# ---- independent IK (Pinocchio) ---------------------------------------------------------------


class PinocchioIK:
    """Damped least squares on Pinocchio's kinematics, many random starts, joint limits by
    clamping (a joint at its limit is held while the step pushes it outward). Shares no code
    with the builder."""

    def __init__(self, urdf: str, roll_free: bool):
        self.model = pin.buildModelFromUrdf(urdf)
        self.data = self.model.createData()
        self.base = self.model.getFrameId("iiwa_link_0")
        self.panel = self.model.getFrameId("panel")
        self.lo = self.model.lowerPositionLimit.copy()
        self.hi = self.model.upperPositionLimit.copy()
        self.roll_free = roll_free
        self.rng = np.random.default_rng(2024)

    def _error(self, q, p_target, R_target):
        pin.framesForwardKinematics(self.model, self.data, q)
        X = self.data.oMf[self.base].inverse() * self.data.oMf[self.panel]
        R_world_base = self.data.oMf[self.base].rotation
        J = pin.computeFrameJacobian(self.model, self.data, q, self.panel, pin.LOCAL_WORLD_ALIGNED)
        J = np.vstack([R_world_base.T @ J[:3], R_world_base.T @ J[3:]])  # base-aligned
        p, R = X.translation, X.rotation
        n, t, up = R_target[:, 2], R_target[:, 0], R_target[:, 1]
        if self.roll_free:
            z_p = R[:, 2]
            e = np.concatenate([p - p_target, [z_p @ t, z_p @ up]])
            rows = [np.cross(z_p, t) @ J[3:], np.cross(z_p, up) @ J[3:]]
            Je = np.vstack([J[:3]] + [r[None, :] for r in rows])
            ok_sign = z_p @ n > 0
        else:
            e = np.concatenate([p - p_target, pin.log3(R @ R_target.T)])
            Je = J
            ok_sign = R[:, 2] @ n > 0 and R[:, 1] @ up > 0
        return e, Je, ok_sign

    def reachable(self, yaw, d, z, s, starts=80, iterations=80) -> bool:
        n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        t = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        up = np.array([0.0, 0.0, 1.0])
        p_target = d * n + s * t + z * up
        R_target = np.column_stack([t, up, n])
        for _ in range(starts):
            q = self.rng.uniform(self.lo, self.hi)
            for _ in range(iterations):
                e, J, ok_sign = self._error(q, p_target, R_target)
                if np.max(np.abs(e)) < 1e-8:
                    if ok_sign:
                        return True
                    break
                # Joints at a limit that the step would push further out are held: solutions
                # on the limits (common at the edge of the workspace) are then reached too.
                free = np.ones(q.size, dtype=bool)
                for _ in range(2):
                    Jf = J * free
                    step = -Jf.T @ np.linalg.solve(Jf @ Jf.T + 1e-9 * np.eye(J.shape[0]), e)
                    pushing = ((q <= self.lo) & (step < 0)) | ((q >= self.hi) & (step > 0))
                    if not np.any(pushing & free):
                        break
                    free &= ~pushing
                step *= min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-12))
                q = np.clip(q + step, self.lo, self.hi)
        return False


# ---- shared builds --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_map():
    contents, report = build_map(small_settings())
    return contents


def _lines(contents):
    for i, yaw in enumerate(contents.yaw_samples_rad):
        for j, d in enumerate(contents.d_grid.nodes()):
            for k, z in enumerate(contents.z_grid.nodes()):
                yield i, float(yaw), j, float(d), k, float(z), contents.intervals(i, j, k)


# ---- correctness against independent checks -----------------------------------------------------


def test_small_map_has_holes_and_gaps_and_empty_lines(small_map):
    counts = [len(iv) for *_, iv in _lines(small_map)]
    assert 0 in counts  # some line is out of reach
    assert max(counts) >= 2  # some line holds more than one interval
    assert sum(1 for c in counts if c >= 1) >= 10


def test_every_interval_lies_within_the_analytic_ring(small_map):
    """The wrist centre w = p - 0.259 n must be 0.3995 .. 0.799 m from the shoulder."""
    for i, yaw, j, d, k, z, iv in _lines(small_map):
        n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        t = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        for lo, hi in iv:
            for s in np.linspace(lo, hi, 9):
                w = d * n + s * t + z * np.array([0, 0, 1.0]) - WRIST_BEHIND_PANEL_M * n
                r = np.linalg.norm(w - np.array([0, 0, SHOULDER_Z_M]))
                assert R_MIN_M - 1e-6 <= r <= R_MAX_M + 1e-6, (i, j, k, s, r)


def _inside_ring(yaw, d, z, s) -> bool:
    n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    t = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    w = d * n + s * t + np.array([0.0, 0.0, z]) - WRIST_BEHIND_PANEL_M * n
    return R_MIN_M <= np.linalg.norm(w - np.array([0.0, 0.0, SHOULDER_Z_M])) <= R_MAX_M


def test_interval_ends_agree_with_pinocchio_ik(small_map):
    """Just inside each end and the middle of each interval: IK reaches them. 1 cm beyond
    each end, and in the middle of every gap: IK does not (checked where the ring does not
    already rule the point out: the ring test covers those)."""
    ik = PinocchioIK(URDF, roll_free=False)
    inside, outside = [], []
    for i, yaw, j, d, k, z, iv in _lines(small_map):
        for m, (lo, hi) in enumerate(iv):
            inside += [(yaw, d, z, lo + 1e-3), (yaw, d, z, hi - 1e-3), (yaw, d, z, 0.5 * (lo + hi))]
            beyond = [lo - 0.01] if m == 0 else []
            beyond += [hi + 0.01] if m == len(iv) - 1 else [0.5 * (hi + iv[m + 1][0])]
            if i == 1:  # yaw 20 deg; yaw 0 is the mirror test's
                outside += [(yaw, d, z, s) for s in beyond if _inside_ring(yaw, d, z, s)]
    assert len(inside) > 100 and len(outside) >= 5
    missed = [point for point in inside if not ik.reachable(*point)]
    assert not missed, missed
    wrongly = [point for point in outside if ik.reachable(*point, starts=40)]
    assert not wrongly, wrongly


def test_straight_ahead_wall_is_mirror_symmetric(small_map):
    """At yaw 0 the arm and its limits are symmetric under y -> -y: the map must be too."""
    for j in range(small_map.d_grid.count):
        for k in range(small_map.z_grid.count):
            iv = small_map.intervals(0, j, k)
            mirrored = -iv[::-1, ::-1]
            assert iv.shape == mirrored.shape, (j, k, iv, mirrored)
            np.testing.assert_allclose(iv, mirrored, atol=2e-3, err_msg=f"node ({j}, {k})")


def test_roll_free_contains_roll_fixed(small_map):
    free, _ = build_map(small_settings(roll_free=True))
    assert free.roll_free
    for i, yaw, j, d, k, z, iv in _lines(small_map):
        wide = free.intervals(i, j, k)
        for lo, hi in iv:
            assert any(a - 1e-6 <= lo and hi <= b + 1e-6 for a, b in wide), (i, j, k, iv, wide)


# ---- determinism ----------------------------------------------------------------------------------


def test_same_seed_same_bytes_whatever_the_process_count():
    settings = small_settings(yaw_samples_deg=(-40.0, -20.0, 0.0, 20.0, 40.0), d_grid=Grid1D(0.2, 0.25, 3),
                              z_grid=Grid1D(0.1, 0.3, 3))
    one, _ = build_map(settings)
    again, _ = build_map(settings)
    two, _ = build_map(BuildSettings(**{**settings.__dict__, "jobs": 2}))
    assert encode_map(one) == encode_map(again)
    assert encode_map(one) == encode_map(two)


def test_workers_inherit_the_context_built_before_the_fork(tmp_path, monkeypatch):
    # The set-up (adam, the NLP, the collision model) is built once in the parent and the
    # forked workers use it: a worker that built its own would write a second line here.
    from hwall_py.mapbuild import builder as builder_module
    from hwall_py.mapbuild.problem import LineSolver

    log = tmp_path / "solvers.txt"
    original = LineSolver.__init__

    def counting_init(self, *args, **kwargs):
        with open(log, "a") as f:
            f.write(f"{os.getpid()}\n")
        original(self, *args, **kwargs)

    monkeypatch.setattr(LineSolver, "__init__", counting_init)
    monkeypatch.setattr(builder_module, "_WORKER", {})
    settings = small_settings(yaw_samples_deg=(-40.0, -20.0, 0.0, 20.0, 40.0), d_grid=Grid1D(0.2, 0.25, 2),
                              z_grid=Grid1D(0.1, 0.3, 2), jobs=2)
    assert len(builder_module.orientation_chains(5)) == 2  # two chains: both workers get one
    build_map(settings)
    assert log.read_text().split() == [str(os.getpid())]


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_temporaries_come_from_the_heap_on_glibc():
    from hwall_py.mapbuild.builder import _heap_for_temporaries

    assert _heap_for_temporaries()


def test_timing_is_recorded_unless_reproducible():
    contents, report = build_map(small_settings(yaw_samples_deg=(0.0,), reproducible=False, d_grid=Grid1D(0.2, 0.25, 2),
                                                z_grid=Grid1D(0.3, 0.1, 2)))
    build = contents.build_settings
    assert build["timing"]["seconds"] > 0 and "created_utc" in build
    assert build["seed"] == 0 and build["solver"]["name"] == "ipopt"
    assert contents.robot.urdf_sha256 == ArmModel.from_urdf(URDF).urdf_sha256
    assert contents.lookup_margin_m >= 0.002


# ---- bad input ------------------------------------------------------------------------------------


def _refused(tmp_path, settings: BuildSettings, *words: str) -> None:
    target = tmp_path / "never.hwmap"
    with pytest.raises(BuildError) as error:
        build_map(settings, output_path=target)
    message = str(error.value)
    for word in words:
        assert word in message, message
    assert not target.exists()
    assert not list(tmp_path.glob(".never.hwmap.tmp-*"))


def test_urdf_without_the_named_frames(tmp_path):
    _refused(tmp_path, small_settings(base_frame="robot_base"), "'robot_base' is not a link", "iiwa_link_0",
             "base frame", "--base-frame")
    _refused(tmp_path, small_settings(panel_frame="board_front"), "'board_front' is not a link", "panel frame",
             "--panel-frame")


def test_missing_urdf(tmp_path):
    _refused(tmp_path, small_settings(urdf_path=str(tmp_path / "absent.urdf")), "does not exist")


def test_fewer_than_six_joints(tmp_path):
    # The chain base -> iiwa_link_5 has five joints.
    _refused(tmp_path, small_settings(panel_frame="iiwa_link_5"), "5 moving joints", "at least 6")


def test_urdf_that_is_not_xml_or_lacks_limits(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    _refused(tmp_path, small_settings(urdf_path=str(bad)), "could not parse URDF", str(bad))
    text = open(URDF).read()
    start = text.index('<joint name="iiwa_joint_3"')
    limit = text.index("<limit", start)
    no_limit = tmp_path / "no_limit.urdf"
    no_limit.write_text(text[:limit] + text[text.index("/>", limit) + 2:])
    _refused(tmp_path, small_settings(urdf_path=str(no_limit)), "could not parse URDF", "iiwa_joint_3")


def test_arm_link_with_a_mesh_collision_shape(tmp_path):
    text = open(URDF).read()
    start = text.index('<link name="iiwa_link_3"')
    at = text.index("<collision>", start)
    mesh = '<collision><geometry><mesh filename="package://x/link3.stl"/></geometry></collision>'
    urdf = tmp_path / "mesh.urdf"
    urdf.write_text(text[:at] + mesh + text[at:])
    _refused(tmp_path, small_settings(urdf_path=str(urdf)), "link 'iiwa_link_3' has a mesh collision shape",
             "primitive collision shapes")


def test_empty_or_inverted_ranges(tmp_path):
    with pytest.raises(grids.GridError, match="inverted"):
        grids.parse_yaw_deg("45:-45:15")
    with pytest.raises(grids.GridError, match="inverted"):
        grids.grid_from_range("0.6:0.1:0.05", "--d-m")
    with pytest.raises(grids.GridError, match="at least 2"):
        grids.grid_from_range("0.1:0.1:0.05", "--z-m")
    with pytest.raises(grids.GridError, match="STEP must be > 0"):
        grids.parse_yaw_deg("-45:45:0")
    _refused(tmp_path, small_settings(yaw_samples_deg=()), "no yaw samples")
    _refused(tmp_path, small_settings(yaw_samples_deg=(30.0, 10.0)), "strictly increasing")
    _refused(tmp_path, small_settings(yaw_samples_deg=(-180.0,)), "outside (-180, 180]")
    _refused(tmp_path, small_settings(d_grid=Grid1D(0.2, 0.05, 1)), "d grid", "at least 2")
    _refused(tmp_path, small_settings(z_grid=Grid1D(0.2, 0.0, 5)), "z grid", "spacing")
    _refused(tmp_path, small_settings(joint_margin_rad=math.radians(200.0)), "margin")


def test_orientation_the_arm_can_never_take(tmp_path):
    # With the four roll joints (A1, A3, A5, A7) held within +-5 deg the flange axis stays
    # near the x-z plane: a board facing sideways (yaw 90 deg) is impossible.
    params = RigParams(lower_limits_deg=(-5, -120, -5, -120, -5, -120, -5), upper_limits_deg=(5, 120, 5, 120, 5, 120, 5))
    urdf = tmp_path / "stiff.urdf"
    urdf.write_text(generate_urdf(params))
    _refused(tmp_path, small_settings(urdf_path=str(urdf), yaw_samples_deg=(0.0, 90.0)), "yaw 90 deg", "never")


# ---- atomic write ---------------------------------------------------------------------------------


@pytest.mark.parametrize("jobs", [1, 2])
def test_ctrl_c_mid_build_writes_nothing(tmp_path, jobs):
    target = tmp_path / "map.hwmap"

    def interrupt(index, stage, fraction):
        if stage == "seeds":
            raise KeyboardInterrupt

    settings = small_settings(jobs=jobs, yaw_samples_deg=(-40.0, -20.0, 0.0, 20.0, 40.0), d_grid=Grid1D(0.2, 0.25, 3),
                              z_grid=Grid1D(0.1, 0.3, 3))
    with pytest.raises(KeyboardInterrupt):
        build_map(settings, output_path=target, on_progress=interrupt)
    assert not target.exists()
    assert os.listdir(tmp_path) == []


def test_failure_mid_build_leaves_the_old_file(tmp_path):
    target = tmp_path / "map.hwmap"
    target.write_bytes(b"the old map")

    def fail(index, stage, fraction):
        if stage == "consensus":
            raise RuntimeError("simulated failure")

    with pytest.raises(RuntimeError, match="simulated"):
        build_map(small_settings(yaw_samples_deg=(0.0,)), output_path=target, on_progress=fail)
    assert target.read_bytes() == b"the old map"
    assert sorted(os.listdir(tmp_path)) == ["map.hwmap"]


def test_written_file_reads_back(tmp_path):
    target = tmp_path / "map.hwmap"
    contents, _ = build_map(small_settings(yaw_samples_deg=(20.0,)), output_path=target)
    assert read_map(target) == contents


# ---- keep behind the wall, grids, kinematics ------------------------------------------------------


def test_keep_behind_the_wall_only_removes_workspace(small_map):
    behind, _ = build_map(small_settings(behind_wall_margin_m=0.05))
    removed = 0.0
    for i, yaw, j, d, k, z, iv in _lines(small_map):
        inner = behind.intervals(i, j, k)
        for lo, hi in inner:
            assert any(a - 1e-6 <= lo and hi <= b + 1e-6 for a, b in iv), (i, j, k, inner, iv)
        removed += float(np.sum(iv[:, 1] - iv[:, 0]) - np.sum(inner[:, 1] - inner[:, 0])) if len(iv) else 0.0
    assert removed > 0.05  # planes near the base lose workspace: the elbow would poke through
    assert behind.build_settings["behind_wall_margin_m"] == 0.05


def test_default_grid_is_the_papers_placed_around_the_reach():
    arm = ArmModel.from_urdf(URDF)
    d_grid, z_grid = grids.default_grids(arm, np.radians(grids.PAPER_YAW_DEG))
    assert (d_grid.count, z_grid.count, d_grid.spacing_m, z_grid.spacing_m) == (38, 31, 0.05, 0.05)
    widest = WRIST_BEHIND_PANEL_M  # the plane whose wrist line passes through the shoulder
    assert np.min(np.abs(d_grid.nodes() - widest)) < 1e-9
    assert d_grid.node(0) < widest - R_MAX_M and d_grid.last() > widest + R_MAX_M
    assert np.min(np.abs(z_grid.nodes() - SHOULDER_Z_M)) < 1e-9
    assert z_grid.last() >= SHOULDER_Z_M + R_MAX_M - 1e-9
    fine_d, fine_z = grids.default_grids(arm, np.radians(grids.PAPER_YAW_DEG), spacing_m=0.02)
    assert fine_d.count == 93 and fine_z.count == 76


def assert_fk_matches_pinocchio(arm, urdf_path: str, seed: int, count: int) -> None:
    """The builder's kinematics (KDL through _core) give Pinocchio's X_BasePanel, its
    geometric Jacobian (from the joint axes and points the builder's Gauss-Newton uses) and
    the collision-sphere centres in their links' frames, on random configurations."""
    model = pin.buildModelFromUrdf(urdf_path)
    data = model.createData()
    base, panel = model.getFrameId("iiwa_link_0"), model.getFrameId("panel")
    Q = np.random.default_rng(seed).uniform(arm.lower_rad, arm.upper_rad, (count, 7))
    R, p, axes, points, centers = arm.fk_batch(Q, with_axes=True, with_spheres=True)
    assert centers.shape == (count, len(arm.collision_spheres), 3) and len(arm.collision_spheres) > 0
    for q, R_q, p_q, a_q, o_q, c_q in zip(Q, R, p, axes, points, centers):
        pin.framesForwardKinematics(model, data, q)
        X_WorldBase = data.oMf[base]
        X = X_WorldBase.inverse() * data.oMf[panel]
        np.testing.assert_allclose(p_q, X.translation, atol=1e-12)
        np.testing.assert_allclose(R_q, X.rotation, atol=1e-12)
        J = pin.computeFrameJacobian(model, data, q, panel, pin.LOCAL_WORLD_ALIGNED)
        R_bw = X_WorldBase.rotation.T
        np.testing.assert_allclose(np.cross(a_q, p_q - o_q).T, R_bw @ J[:3], atol=1e-12)
        np.testing.assert_allclose(a_q.T, R_bw @ J[3:], atol=1e-12)
        for sphere, c in zip(arm.collision_spheres, c_q):
            X_BaseLink = X_WorldBase.inverse() * data.oMf[model.getFrameId(sphere.link)]
            np.testing.assert_allclose(c, X_BaseLink.act(sphere.center_link_m), atol=1e-12)
    # One configuration at a time gives the batch's numbers, bit for bit.
    np.testing.assert_array_equal(arm.fk(Q[1])[:3, 3], p[1])


def test_kdl_kinematics_and_ring_match_pinocchio_and_the_reference():
    arm = ArmModel.from_urdf(URDF)
    assert arm.joint_names == [f"iiwa_joint_{i}" for i in range(1, 8)]
    assert arm.arm_links[0] == "iiwa_link_0" and arm.arm_links[-1] == "iiwa_link_7"
    assert_fk_matches_pinocchio(arm, URDF, seed=3, count=50)
    ring = arm.ring_bound()
    assert ring is not None
    np.testing.assert_allclose(ring.shoulder_m, [0, 0, SHOULDER_Z_M], atol=1e-12)
    np.testing.assert_allclose(ring.wrist_in_panel_m, [0, 0, -WRIST_BEHIND_PANEL_M], atol=1e-12)
    assert ring.r_max_m == pytest.approx(R_MAX_M, abs=1e-8)
    assert ring.r_min_m == pytest.approx(R_MIN_M, abs=1e-8)
    assert arm.base_turn_sign() == 1.0


def test_kdl_kinematics_match_adam(tmp_path):
    """The two kinematics the builder uses (KDL in the checks and the Gauss-Newton, adam's
    CasADi expressions in IPOPT) agree, spheres included."""
    import casadi as cs

    arm = ArmModel.from_urdf(URDF)
    q, R_sx, p_sx, centers_sx = arm.casadi_panel_pose()
    f = cs.Function("pose", [q], [R_sx, p_sx] + centers_sx)
    Q = np.random.default_rng(5).uniform(arm.lower_rad, arm.upper_rad, (10, 7))
    R, p, centers = arm.fk_batch(Q, with_spheres=True)
    for k, q_k in enumerate(Q):
        out = f(q_k)
        np.testing.assert_allclose(np.array(out[0]), R[k], atol=1e-12)
        np.testing.assert_allclose(np.array(out[1]).ravel(), p[k], atol=1e-12)
        for m, c in enumerate(out[2:]):
            np.testing.assert_allclose(np.array(c).ravel(), centers[k, m], atol=1e-12)


def test_cli_builds_and_refuses(tmp_path, capsys):
    import argparse

    from hwall_py.mapbuild import cli

    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    target = tmp_path / "cli.hwmap"
    args = parser.parse_args(["-o", str(target), "--yaw-deg", "10", "--d-m", "0.2:0.45:0.25", "--z-m", "0.3:0.4:0.1",
                              "--quiet", "--reproducible", "--jobs", "1"])
    assert cli.run(args) == 0
    assert read_map(target).orientation_count == 1
    assert "wrote" in capsys.readouterr().out
    bad = tmp_path / "bad.hwmap"
    args = parser.parse_args(["-o", str(bad), "--yaw-deg", "30:10:5", "--quiet"])
    assert cli.run(args) == 2
    assert "inverted" in capsys.readouterr().err
    assert not bad.exists()


def test_without_the_arm_structure_the_same_map(monkeypatch, small_map):
    """With no ring (as for an arm without a spherical wrist and shoulder point) and no turned
    seeds, every end comes from IPOPT and the ring's holes from the gap probes: the map must
    come out the same."""
    monkeypatch.setattr(ArmModel, "ring_bound", lambda self, margin_rad=0.0: None)
    monkeypatch.setattr(ArmModel, "base_turn_sign", lambda self: None)
    generic, report = build_map(small_settings(yaw_samples_deg=(20.0,), seed=1))
    assert sum(s["ends_certified_by_ring"] for s in report.orientation_stats) == 0
    for j in range(SMALL_D.count):
        for k in range(SMALL_Z.count):
            expected = small_map.intervals(1, j, k)
            got = generic.intervals(0, j, k)
            assert got.shape == expected.shape, (j, k, got, expected)
            np.testing.assert_allclose(got, expected, atol=2e-3, err_msg=f"node ({j}, {k})")


def test_kdl_kinematics_with_general_axes_match_pinocchio(tmp_path):
    """Joint axes other than +z (KDL rotates about any axis; Pinocchio has a separate joint
    model for unaligned axes)."""
    text = open(URDF).read()
    for name, axis in (("iiwa_joint_2", "0 0 -1"), ("iiwa_joint_4", "0.6 0 0.8"), ("iiwa_joint_6", "0 1 0")):
        start = text.index(f'<joint name="{name}"')
        at = text.index('<axis xyz="0 0 1"/>', start)
        text = text[:at] + f'<axis xyz="{axis}"/>' + text[at + len('<axis xyz="0 0 1"/>'):]
    urdf = tmp_path / "axes.urdf"
    urdf.write_text(text)
    arm = ArmModel.from_urdf(str(urdf))
    assert_fk_matches_pinocchio(arm, str(urdf), seed=4, count=20)
