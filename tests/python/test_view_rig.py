"""The viewer's rig (hwall_py.view.rig_model) and its drawing turn (SessionScene.flush), no
browser: the cached model is the URDF's (forward kinematics against yourdfpy), the cache is
keyed by the URDF's content and rebuilt when it changes or is damaged, and a drawing turn
sends only what changed since the last one."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from hwall_py.session.run import free_port

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "description" / "hwall_rig.urdf"
HOME_RAD = [0.0, math.radians(30), 0.0, math.radians(-90), 0.0, math.radians(-30), 0.0]


def test_the_model_moves_like_yourdfpy(tmp_path):
    yourdfpy = pytest.importorskip("yourdfpy")
    from hwall_py.view.rig_model import load_model

    model, from_cache = load_model(URDF, tmp_path)
    assert not from_cache
    cached, from_cache = load_model(URDF, tmp_path)
    assert from_cache
    urdf = yourdfpy.URDF.load(str(URDF))
    assert cached.joint_names == list(urdf.actuated_joint_names)
    rng = np.random.default_rng(15)
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, len(cached.joint_names))
        urdf.update_cfg(q)
        world = cached.world_transforms(q)
        for i, link in enumerate(cached.link_names):
            np.testing.assert_allclose(world[i], urdf.get_transform(link, urdf.base_link), atol=1e-9,
                                       err_msg=f"link {link} at q={q}")
    # The cached geometry is what was built: light primitives, every visual of the URDF.
    assert len(cached.mesh_nodes) == len(urdf.scene.geometry)
    assert sum(len(f) for f in cached.mesh_faces) == sum(len(f) for f in model.mesh_faces) < 2000
    assert all(a.dtype == np.float32 for a in cached.mesh_vertices)
    assert any(node.endswith("/board_link/" + node.rsplit("/", 1)[1]) for node in cached.mesh_nodes)


def test_the_cache_follows_the_urdf(tmp_path):
    from hwall_py.view.rig_model import load_model, urdf_key

    urdf = tmp_path / "rig.urdf"
    urdf.write_text(URDF.read_text())
    cache = tmp_path / "cache"
    first, _ = load_model(urdf, cache)
    assert len(list(cache.glob("rig-*.npz"))) == 1
    # A changed URDF (the board's colour) is another key: read again, not the old cache.
    urdf.write_text(URDF.read_text().replace('rgba="0.75 0.9 1 0.4"', 'rgba="1 0 0 1"'))
    assert urdf_key(urdf) != first.key
    changed, from_cache = load_model(urdf, cache)
    assert not from_cache and changed.key == urdf_key(urdf)
    assert [255, 0, 0] in changed.mesh_rgb.tolist() and [255, 0, 0] not in first.mesh_rgb.tolist()
    assert len(list(cache.glob("rig-*.npz"))) == 2
    again, from_cache = load_model(urdf, cache)
    assert from_cache and again.mesh_rgb.tolist() == changed.mesh_rgb.tolist()


def test_a_damaged_cache_is_rebuilt(tmp_path, capsys):
    from hwall_py.view.rig_model import load_model

    model, _ = load_model(URDF, tmp_path)
    (path,) = tmp_path.glob("rig-*.npz")
    path.write_bytes(path.read_bytes()[:100])
    rebuilt, from_cache = load_model(URDF, tmp_path)
    assert not from_cache, "a truncated cache must not be used"
    assert "unreadable" in capsys.readouterr().err
    assert rebuilt.mesh_rgb.tolist() == model.mesh_rgb.tolist()
    assert load_model(URDF, tmp_path)[1], "and is written again"


def test_an_unwritable_cache_costs_only_the_cache(tmp_path, capsys):
    from hwall_py.view.rig_model import load_model

    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    model, from_cache = load_model(URDF, blocker / "cache")
    assert not from_cache and model.joint_names
    assert "cannot write the rig cache" in capsys.readouterr().err


def test_unsupported_joints_are_refused_by_name(tmp_path):
    pytest.importorskip("yourdfpy")
    from hwall_py.view.rig_model import load_model

    urdf = tmp_path / "rig.urdf"
    urdf.write_text(URDF.read_text().replace('name="iiwa_joint_3" type="revolute"',
                                             'name="iiwa_joint_3" type="floating"'))
    with pytest.raises(ValueError, match="iiwa_joint_3.*floating"):
        load_model(urdf, tmp_path / "cache")


@pytest.fixture
def scene(tmp_path):
    from hwall_py.view.scene import SessionScene

    s = SessionScene(str(URDF), port=free_port(), cache_dir=tmp_path / "cache", draw_thread=False)
    yield s
    s.close()


def test_a_drawing_turn_sends_only_what_changed(scene):
    # A burst of joint states between two turns: one turn draws the last one.
    for k in range(100):
        q = list(HOME_RAD)
        q[0] = 0.001 * k
        scene.set_joints(q)
    sent = scene.flush()
    assert sent["kinds"] == 1 and sent["frames"] == 4, "joints 1, 2, 4 and 6 left zero: four links moved"
    assert scene._frames[scene.rig.index("iiwa_link_1")].wxyz == pytest.approx(
        (math.cos(0.5 * 0.099), 0.0, 0.0, math.sin(0.5 * 0.099))), "the last joint state is the one drawn"
    assert scene.flush() == {"frames": 0, "texts": 0, "kinds": 0}, "nothing new: nothing sent"
    q = list(HOME_RAD)
    q[0] = 0.099
    q[6] = 0.5
    scene.set_joints(q)
    sent = scene.flush()
    assert sent["frames"] == 1, "only the wrist moved"
    scene.set_joints(HOME_RAD)
    sent = scene.flush()
    assert sent["frames"] == 2 and scene.board_text.value.startswith("x ")


def test_panel_texts_are_sent_when_changed_at_most_text_hz(scene):
    from hwall_py.view.scene import TEXT_HZ

    time.sleep(1.0 / TEXT_HZ)
    scene.set_status(2, 5, True, 12.3, 0.0)
    assert scene.flush()["texts"] == 4
    assert (scene.mode_text.value, scene.force_text.value) == ("HOLD", "12.3")
    scene.set_status(2, 5, True, 12.4, 0.0)
    assert scene.flush()["texts"] == 0, "a second change within 1/TEXT_HZ waits"
    assert scene.force_text.value == "12.3"
    time.sleep(1.0 / TEXT_HZ)
    assert scene.flush()["texts"] == 1, "and is sent at the next turn after it (only the force changed)"
    assert scene.force_text.value == "12.4"


def test_bad_values_are_refused_at_the_setter(scene):
    with pytest.raises(ValueError, match="7 finite joint positions"):
        scene.set_joints([0.0] * 6)
    with pytest.raises(ValueError, match="7 finite joint positions"):
        scene.set_joints([math.nan] * 7)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        scene.set_slice(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="finite x, y, yaw"):
        scene.place_building(0.0, math.inf, 0.0)
    assert scene.flush()["kinds"] == 0


def test_link_rotations_are_sent_as_their_quaternions():
    from hwall_py.view.rig_model import _rotation
    from hwall_py.view.scene import wxyz_of_matrix

    rng = np.random.default_rng(15)
    for _ in range(200):  # every branch of the conversion: angles up to and beyond a half turn
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(-math.pi, math.pi)
        w, x, y, z = wxyz_of_matrix(_rotation(axis, angle))
        expected = np.array([math.cos(angle / 2), *(math.sin(angle / 2) * axis)])
        expected *= 1.0 if expected[0] >= 0 else -1.0
        np.testing.assert_allclose((w, x, y, z), expected, atol=1e-9, err_msg=f"axis {axis}, angle {angle}")
    assert wxyz_of_matrix(np.diag([1.0, -1.0, -1.0]))[:2] == pytest.approx((0.0, 1.0)), "a half turn about x"
