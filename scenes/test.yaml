# The small test scene (tests/python/test_vr_*.py, tests/ros/vr_node.test): a 3 m x 3 m room.
# The avatar starts facing the touchable front wall (x = 2 m); a door in the left wall (y = 1.5 m)
# opens outward; a pillar and a mirror are decoration. Format: docs/vr.md.
name: test
frame: vr_world
avatar_start: {x_m: 0.0, y_m: 0.0, yaw_deg: 0}
walls:
  - {id: front, from_m: [2.0, -1.5], to_m: [2.0, 1.5], height_m: 2.5}
  - {id: back, from_m: [-1.0, 1.5], to_m: [-1.0, -1.5], height_m: 2.5}
  - {id: right, from_m: [2.0, -1.5], to_m: [-1.0, -1.5], height_m: 2.5}
  - {id: left_a, from_m: [-1.0, 1.5], to_m: [0.5, 1.5], height_m: 2.5}
  - {id: left_b, from_m: [1.4, 1.5], to_m: [2.0, 1.5], height_m: 2.5}
doors:
  - {id: door, hinge_m: [0.5, 1.5], closed_toward_deg: 0, width_m: 0.9, height_m: 2.1, opens: ccw,
     opening_limit_deg: 90, stiffness_n_per_m: 200, damping_n_s_per_m: 20}
mirrors:
  - {id: mirror, from_m: [-0.98, -0.5], to_m: [-0.98, 0.5], bottom_m: 0.5, top_m: 2.0}
pillars:
  - {id: pillar, center_m: [0.5, -0.8], radius_m: 0.15, height_m: 2.5}
