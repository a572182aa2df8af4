"""Collision-aware maps (issue 12): the builder removes what no collision-free configuration
reaches; the description's wrist lets A6 fold through +-120 deg; keep-out boxes; the header.

The independent check here is the test's own: random-start damped least squares on
Pinocchio (not the builder's Gauss-Newton), accepting only configurations the rig's
collision model calls free at zero margin.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from hwall_py.description import DEFAULT_URDF_PATH
from hwall_py.description.collision import CollisionSettings, CollisionSettingsError, RigCollisionModel, load_keep_out
from hwall_py.mapbuild.builder import BuildError, BuildSettings, build_map
from hwall_py.maps.mapfile import Grid1D

URDF = str(DEFAULT_URDF_PATH)
CART_HALF_X_M, CART_HALF_Y_M = 0.34, 0.3025  # cart 0.68 x 0.605 m, its top at the base frame's z = 0

# Planes through and in front of the cart, heights from below its top to hip height.
NEAR_CART_D = Grid1D(-0.2, 0.15, 7)  # -0.2 .. 0.7 m
NEAR_CART_Z = Grid1D(-0.45, 0.15, 5)  # -0.45 .. 0.15 m


def settings(**kw) -> BuildSettings:
    base = dict(urdf_path=URDF, yaw_samples_deg=(0.0,), d_grid=NEAR_CART_D, z_grid=NEAR_CART_Z, jobs=1, reproducible=True)
    base.update(kw)
    return BuildSettings(**base)


@pytest.fixture(scope="module")
def maps():
    free, _ = build_map(settings())
    kinematic, _ = build_map(settings(collision=None))
    return free, kinematic


def _claims(contents, step=0.01):
    """(d, z, s) points inside the stored intervals (yaw 0: x = d, y = s)."""
    for j, d in enumerate(contents.d_grid.nodes()):
        for k, z in enumerate(contents.z_grid.nodes()):
            for lo, hi in contents.intervals(0, j, k):
                for s in np.arange(lo, hi + 1e-12, step):
                    yield float(d), float(z), float(s)


def _in_cart(d, z, s) -> bool:
    return abs(d) < CART_HALF_X_M and abs(s) < CART_HALF_Y_M and z < 0.0


def test_the_joint_limit_map_claims_the_cart_and_the_collision_map_does_not(maps):
    free, kinematic = maps
    assert sum(_in_cart(*p) for p in _claims(kinematic)) > 10  # the old maps' fault
    inside = [p for p in _claims(free) if _in_cart(*p)]
    assert not inside, inside[:5]


def test_collision_map_only_removes_workspace(maps):
    free, kinematic = maps
    removed = 0.0
    for j in range(free.d_grid.count):
        for k in range(free.z_grid.count):
            a, b = free.intervals(0, j, k), kinematic.intervals(0, j, k)
            for lo, hi in a:
                assert any(blo - 1e-9 <= lo and hi <= bhi + 1e-9 for blo, bhi in b), (j, k, lo, hi, b)
            removed += sum(h - l for l, h in b) - sum(h - l for l, h in a)
    assert removed > 0.5  # metres of line


def test_header_stores_the_collision_settings(maps):
    free, kinematic = maps
    c = free.build_settings["collision"]
    assert c["margin_m"] == 0.01 and c["policy"] == "hwall-collision-1" and c["keep_out"] == []
    assert c["keep_out_sha256"] == "0" * 64 and c["counts"]["samples"] > c["counts"]["samples_free"] > 0
    assert kinematic.build_settings["collision"] is None


class FreeIK:
    """Damped least squares from random starts on Pinocchio; a solution counts only if the
    collision model calls it free (margin 0). Shares nothing with the builder's solver."""

    def __init__(self):
        self.collision = RigCollisionModel(URDF, CollisionSettings(margin_m=0.0))
        self.model = pin.buildModelFromUrdf(URDF)
        self.data = self.model.createData()
        self.base = self.model.getFrameId("iiwa_link_0")
        self.panel = self.model.getFrameId("panel")
        self.lo, self.hi = self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()
        self.rng = np.random.default_rng(77)

    def free_solution(self, d, z, s, starts=150, iterations=60):
        p_target = np.array([d, s, z])
        R_target = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # yaw 0: [t, up, n]
        for _ in range(starts):
            q = self.rng.uniform(self.lo, self.hi)
            for _ in range(iterations):
                pin.framesForwardKinematics(self.model, self.data, q)
                X_WB = self.data.oMf[self.base]
                X = X_WB.inverse() * self.data.oMf[self.panel]
                e = np.concatenate([X.translation - p_target, pin.log3(X.rotation @ R_target.T)])
                if np.max(np.abs(e)) < 1e-8:
                    if self.collision.free(q[None, :])[0]:
                        return q
                    break
                J = pin.computeFrameJacobian(self.model, self.data, q, self.panel, pin.LOCAL_WORLD_ALIGNED)
                J = np.vstack([X_WB.rotation.T @ J[:3], X_WB.rotation.T @ J[3:]])
                step = -J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(6), e)
                step *= min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-12))
                q = np.clip(q + step, self.lo, self.hi)
        return None


def test_stored_ends_have_a_collision_free_configuration(maps):
    free, _ = maps
    ik = FreeIK()
    points = []
    for j, d in enumerate(free.d_grid.nodes()):
        for k, z in enumerate(free.z_grid.nodes()):
            for lo, hi in free.intervals(0, j, k):
                # 1 mm inside: at an end on the ring the arm is stretched straight, where this
                # plain damped least squares converges too slowly to decide.
                points += [(float(d), float(z), lo + 1e-3), (float(d), float(z), hi - 1e-3), (float(d), float(z), 0.5 * (lo + hi))]
    rng = np.random.default_rng(3)
    chosen = [points[i] for i in rng.choice(len(points), size=min(40, len(points)), replace=False)]
    missing = [p for p in chosen if ik.free_solution(*p) is None]
    assert len(missing) <= 1, missing  # evidence, not proof: random starts can miss a thin branch


def test_two_processes_give_the_same_bytes_as_one_with_collisions_on():
    """The collision filter's random starts, frontier seeds and bisection draw from each
    orientation's own generator, so the map does not depend on --jobs (five yaws: two chains,
    so jobs=2 really runs two worker processes)."""
    from hwall_py.mapbuild.builder import orientation_chains
    from hwall_py.maps.mapfile import encode_map

    yaws = (-40.0, -20.0, 0.0, 20.0, 40.0)
    assert len(orientation_chains(len(yaws))) == 2
    small = settings(yaw_samples_deg=yaws, d_grid=Grid1D(0.0, 0.2, 3), z_grid=Grid1D(-0.25, 0.15, 3))
    one, _ = build_map(small)
    two, _ = build_map(BuildSettings(**{**small.__dict__, "jobs": 2}))
    counts = one.build_settings["collision"]["counts"]
    assert counts["samples_free"] < counts["samples"]  # the filter did cut something
    assert encode_map(one) == encode_map(two)


def test_a_keep_out_box_removes_what_it_covers(tmp_path, maps):
    free, _ = maps
    path = tmp_path / "room.yaml"
    path.write_text("keep_out:\n  - name: wall\n    center_m: [0.75, 0.0, -0.2]\n    size_m: [0.2, 2.0, 1.0]\n")
    boxed, _ = build_map(settings(collision=CollisionSettings(0.01, str(path))))
    c = boxed.build_settings["collision"]
    assert c["keep_out"][0]["name"] == "wall" and c["keep_out_sha256"] != "0" * 64
    # The board's front face at d = 0.7 would be inside the box: nothing left on that plane.
    j = int(round((0.7 - NEAR_CART_D.origin_m) / NEAR_CART_D.spacing_m))
    assert sum(len(boxed.intervals(0, j, k)) for k in range(NEAR_CART_Z.count)) == 0
    assert sum(len(free.intervals(0, j, k)) for k in range(NEAR_CART_Z.count)) > 0
    # Elsewhere the box only removes: in total, and per line up to one sample step (the two
    # builds' random seeds differ where their blocked samples differ, so a cut end can land a
    # few mm further out in either; both ends are verified free configurations).
    step = boxed.build_settings["collision"]["sample_step_m"]
    total_boxed = total_free = 0.0
    for jj in range(NEAR_CART_D.count):
        for k in range(NEAR_CART_Z.count):
            b = sum(h - l for l, h in boxed.intervals(0, jj, k))
            f = sum(h - l for l, h in free.intervals(0, jj, k))
            assert b <= f + step, (jj, k, b, f)
            total_boxed, total_free = total_boxed + b, total_free + f
    assert total_boxed < total_free


def test_bad_keep_out_files_are_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    for text, words in (("keep_out: 3\n", "list"), ("keep_out:\n  - {name: a, center_m: [0, 0], size_m: [1, 1, 1]}\n", "3"),
                        ("keep_out:\n  - {name: a, center_m: [0, 0, 0], size_m: [1, 0, 1]}\n", "> 0")):
        bad.write_text(text)
        with pytest.raises(CollisionSettingsError, match=words):
            load_keep_out(bad)
        with pytest.raises(BuildError, match=words):
            build_map(settings(collision=CollisionSettings(0.01, str(bad))))
    with pytest.raises(BuildError, match="does not exist"):
        build_map(settings(collision=CollisionSettings(0.01, str(tmp_path / "none.yaml"))))
    with pytest.raises(BuildError, match="margin"):
        build_map(settings(collision=CollisionSettings(-0.01)))


# ---- the description's shapes -------------------------------------------------------------------


def _self_pairs_only(model: RigCollisionModel, q):
    return [p for p in model.colliding_pairs(q) if not any(b in ("cart", "floor") for b in p[:2])]


@pytest.mark.parametrize("joint", [1, 3, 5])  # A2, A4, A6
def test_each_bending_joint_folds_its_full_range_without_self_collision(joint):
    """A2, A4 and A6 reach +-120 deg on the real arm; the model's shapes must let them, with
    the default 1 cm clearance (the old wrist capsules touched above |A6| = 105 deg)."""
    model = RigCollisionModel(URDF, CollisionSettings(0.01))
    for a6 in np.radians(np.linspace(-120.0, 120.0, 97)):
        for a7 in np.radians([0.0, 45.0, 90.0, 175.0]):
            q = np.zeros(7)
            q[joint] = a6
            q[6] = a7
            assert not _self_pairs_only(model, q), (joint, math.degrees(a6), _self_pairs_only(model, q))


def test_the_wrist_clearance_at_full_fold_is_as_documented():
    model = RigCollisionModel(URDF, CollisionSettings(0.0))
    q = np.zeros(7)
    q[5] = math.radians(120.0)
    d = model.min_distances(q)[("iiwa_link_5", "iiwa_link_7")]
    assert 0.011 < d < 0.013, d  # 12 mm (docs/robot_description.md)


def test_rest_poses_are_free_with_the_margin():
    model = RigCollisionModel(URDF, CollisionSettings(0.01))
    for q_deg in ((0, 0, 0, 0, 0, 0, 0), (0, 30, 0, -90, 0, -30, 0)):
        assert not model.colliding_pairs(np.radians(q_deg)), q_deg


# ---- hwall map check measures it --------------------------------------------------------------


def test_check_reports_blocked_claims_of_the_joint_limit_map_and_none_of_the_collision_map(maps):
    from hwall_py.mapcheck.check import CheckSettings, oracle_for_map, run_check

    free, kinematic = maps
    settings = CheckSettings(samples=300, boundary_lines=0, seed=5)
    old = run_check(kinematic, oracle_for_map(kinematic, URDF), settings)
    new = run_check(free, oracle_for_map(free, URDF), settings)
    f_old, f_new = old.figures(), new.figures()
    assert f_old["map_claims_collision_free"] < 0.9  # the joint-limit map claims the cart
    assert f_old["map_claims_blocked"] > 5
    assert f_new["map_claims_collision_free"] >= 0.99, new.blocked_summary()
    # where the blocked claims are: listed with the pair of bodies that touched
    blocked = old.to_json()["blocked_claims"]
    assert blocked and all(len(b["p_base_m"]) == 3 for b in blocked)
    assert any(any("cart" in p[:2] or "floor" in p[:2] for p in b["pairs"]) for b in blocked)
    assert "blocked claims:" in "\n".join(old.blocked_summary())
    # the header's settings reach the oracle: recall and boundaries are judged at the map's margin
    spec = oracle_for_map(free, URDF)
    assert spec.map_collision.margin_m == 0.01 and spec.claims_collision.margin_m == 0.0
    assert oracle_for_map(kinematic, URDF).map_collision is None
    assert oracle_for_map(free, URDF, collision_check=False).claims_collision is None


# ---- the shipped maps ---------------------------------------------------------------------------

# Claims of the shipped roll-fixed map before issue 12 (joint limits only) for which
# `hwall map check` found no collision-free configuration (its blocked_claims, old URDF):
# (yaw deg, panel centre in the base frame, m): the panel inside the cart box, and at hip
# height in front of it (x 0.51 .. 0.69 m, z <= 0.05 m).
OLD_MAP_BLOCKED_CLAIMS = (
    (-45.0, (0.1738, 0.0245, -0.0288)),   # cart - iiwa_link_5
    (-45.0, (-0.0587, -0.1367, -0.1906)),  # cart - iiwa_link_4
    (-45.0, (-0.2906, -0.0613, -0.1776)),  # cart - iiwa_link_4
    (-30.0, (0.6231, 0.0016, -0.1438)),   # cart - iiwa_link_5
    (-30.0, (0.5919, 0.12, -0.0372)),     # cart - iiwa_link_5
    (-30.0, (0.5429, -0.2276, -0.0129)),  # cart - iiwa_link_4, iiwa_link_5
)


def test_the_shipped_map_refuses_what_the_old_one_claimed_in_collision():
    from hwall_py.maps.reachability import ReachabilityMap

    path = DEFAULT_URDF_PATH.parents[1] / "maps" / "iiwa7_board_roll_fixed.hwmap"
    lookup = ReachabilityMap.load(path)
    for yaw_deg, p in OLD_MAP_BLOCKED_CLAIMS:
        assert not lookup.reachable(math.radians(yaw_deg), np.array([p]))[0], (yaw_deg, p)


@pytest.mark.parametrize("name", ["iiwa7_board_roll_fixed.hwmap", "iiwa7_board_roll_free.hwmap"])
def test_the_shipped_maps_claim_nothing_inside_the_cart(name):
    from hwall_py.maps.reachability import ReachabilityMap

    path = DEFAULT_URDF_PATH.parents[1] / "maps" / name
    lookup = ReachabilityMap.load(path)
    rng = np.random.default_rng(12)
    points = np.column_stack([rng.uniform(-CART_HALF_X_M, CART_HALF_X_M, 4000),
                              rng.uniform(-CART_HALF_Y_M, CART_HALF_Y_M, 4000), rng.uniform(-0.84, 0.0, 4000)])
    for yaw_deg in (-45, -30, -15, 0, 15, 30, 45):
        assert not np.any(lookup.reachable(math.radians(yaw_deg), points)), (name, yaw_deg)
