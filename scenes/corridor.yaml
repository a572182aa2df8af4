# A corridor with doors: 12 m along +x, 2 m wide, crossed at x = 4 m and x = 8 m by double doors
# (two leaves each, hinged on the side walls, opening away from the start). Format: docs/vr.md.
name: corridor
frame: vr_world
avatar_start: {x_m: 1.0, y_m: 0.0, yaw_deg: 0}
walls:
  - {id: side_right, from_m: [0.0, -1.0], to_m: [12.0, -1.0], height_m: 2.6}
  - {id: side_left, from_m: [0.0, 1.0], to_m: [12.0, 1.0], height_m: 2.6}
  - {id: start_end, from_m: [0.0, 1.0], to_m: [0.0, -1.0], height_m: 2.6}
  - {id: far_end, from_m: [12.0, -1.0], to_m: [12.0, 1.0], height_m: 2.6}
doors:
  - {id: door_1_right, hinge_m: [4.0, -1.0], closed_toward_deg: 90, width_m: 0.95, height_m: 2.1, opens: cw,
     opening_limit_deg: 90, stiffness_n_per_m: 200, damping_n_s_per_m: 20}
  - {id: door_1_left, hinge_m: [4.0, 1.0], closed_toward_deg: -90, width_m: 0.95, height_m: 2.1, opens: ccw,
     opening_limit_deg: 90, stiffness_n_per_m: 200, damping_n_s_per_m: 20}
  - {id: door_2_right, hinge_m: [8.0, -1.0], closed_toward_deg: 90, width_m: 0.95, height_m: 2.1, opens: cw,
     opening_limit_deg: 90, stiffness_n_per_m: 300, damping_n_s_per_m: 30}
  - {id: door_2_left, hinge_m: [8.0, 1.0], closed_toward_deg: -90, width_m: 0.95, height_m: 2.1, opens: ccw,
     opening_limit_deg: 90, stiffness_n_per_m: 300, damping_n_s_per_m: 30}
