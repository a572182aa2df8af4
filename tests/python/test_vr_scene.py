"""Scene files (hwall_py/vr/scene.py, docs/vr.md): the shipped scenes load, and each kind of bad
scene is refused with a message naming the file, the key and the fix."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from hwall_py.vr.scene import SceneError, load_scene, parse_scene, shipped_scene_path


def _minimal() -> dict:
    return {
        "name": "t",
        "avatar_start": {"x_m": 0.0, "y_m": 0.0, "yaw_deg": 0.0},
        "walls": [{"id": "w", "from_m": [1.0, -1.0], "to_m": [1.0, 1.0], "height_m": 2.5}],
        "doors": [{"id": "d", "hinge_m": [0.0, 1.0], "closed_toward_deg": 0.0, "width_m": 0.9, "height_m": 2.1,
                   "opens": "ccw", "opening_limit_deg": 90.0, "stiffness_n_per_m": 200.0,
                   "damping_n_s_per_m": 20.0}],
    }


@pytest.mark.parametrize("name,walls,doors", [("test", 5, 1), ("gym", 10, 2), ("corridor", 4, 4)])
def test_shipped_scenes_load(name, walls, doors):
    scene = load_scene(shipped_scene_path(name))
    assert scene.name == name
    assert (len(scene.walls), len(scene.doors)) == (walls, doors)


def test_gym_has_the_papers_objects():
    gym = load_scene(shipped_scene_path("gym"))
    assert gym.mirrors and gym.pillars and gym.doors and gym.walls


def test_door_geometry_push_side_faces_away_from_the_swing():
    scene = parse_scene(_minimal())
    door = scene.doors[0]
    # Shut along +x from (0, 1); opening ccw swings the free edge toward +y, so it is pushed from -y.
    np.testing.assert_allclose(door.leaf_end_m(0.0), [0.9, 1.0], atol=1e-12)
    np.testing.assert_allclose(door.leaf_end_m(math.pi / 2), [0.0, 1.9], atol=1e-12)
    np.testing.assert_allclose(door.push_normal(0.0), [0.0, -1.0], atol=1e-12)


def _error(data, tmp_path) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert str(path) in message  # the file is named
    return message


def test_unknown_key_is_named_with_the_known_ones(tmp_path):
    data = _minimal()
    data["walls"][0]["hieght_m"] = 2.0
    message = _error(data, tmp_path)
    assert "walls[0].hieght_m" in message and "height_m" in message and "remove it" in message


def test_unknown_top_level_key(tmp_path):
    data = _minimal()
    data["lights"] = []
    assert "scene.lights" in _error(data, tmp_path)


def test_zero_length_wall(tmp_path):
    data = _minimal()
    data["walls"][0]["to_m"] = [1.0, -1.0]
    message = _error(data, tmp_path)
    assert "zero-length wall" in message and "walls[0] (w)" in message and "move to_m" in message


def test_overlapping_doors(tmp_path):
    data = _minimal()
    other = dict(data["doors"][0], id="d2", hinge_m=[0.5, 1.0])  # half a leaf further along: same floor
    data["doors"].append(other)
    message = _error(data, tmp_path)
    assert "overlap" in message and "'d'" in message and "'d2'" in message and "doors[1]" in message


def test_adjacent_doors_do_not_overlap():
    data = _minimal()
    data["doors"].append(dict(data["doors"][0], id="d2", hinge_m=[1.8, 1.0], closed_toward_deg=180.0, opens="cw"))
    assert len(parse_scene(data).doors) == 2  # the corridor's double doors: leaves meet, sweeps do not


def test_missing_key_duplicate_id_bad_number_and_enum(tmp_path):
    data = _minimal()
    del data["doors"][0]["width_m"]
    assert "doors[0].width_m: missing" in _error(data, tmp_path)
    data = _minimal()
    data["doors"][0]["id"] = "w"
    assert "used twice" in _error(data, tmp_path)
    data = _minimal()
    data["walls"][0]["height_m"] = "2.5"
    assert "walls[0].height_m" in _error(data, tmp_path)
    data = _minimal()
    data["doors"][0]["opens"] = "left"
    assert "['ccw', 'cw']" in _error(data, tmp_path)
    data = _minimal()
    data["doors"][0]["opening_limit_deg"] = 200
    assert "opening_limit_deg" in _error(data, tmp_path)
    data = _minimal()
    data["walls"][0]["height_m"] = -1.0
    assert "must be > 0" in _error(data, tmp_path)


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("walls: [\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(bad)
