# The paper's gym (H-Wall, Experiment 2: "an indoor gym with touchable vertical walls, mirrors,
# and doors"): a 10 m x 8 m hall with a mirror wall, two pillars and a partition, and two doors in
# its west wall to a locker room. The doors open out of the hall (pushed from inside).
# Our layout: the paper gives no dimensions. Format: docs/vr.md.
name: gym
frame: vr_world
avatar_start: {x_m: 5.0, y_m: 2.0, yaw_deg: 90}
walls:
  - {id: south, from_m: [0.0, 0.0], to_m: [10.0, 0.0], height_m: 3.0}
  - {id: east, from_m: [10.0, 0.0], to_m: [10.0, 8.0], height_m: 3.0}
  - {id: north, from_m: [10.0, 8.0], to_m: [0.0, 8.0], height_m: 3.0}
  - {id: west_1, from_m: [0.0, 0.0], to_m: [0.0, 3.0], height_m: 3.0}
  - {id: west_2, from_m: [0.0, 3.9], to_m: [0.0, 5.5], height_m: 3.0}
  - {id: west_3, from_m: [0.0, 6.4], to_m: [0.0, 8.0], height_m: 3.0}
  - {id: partition, from_m: [5.5, 6.0], to_m: [8.5, 6.0], height_m: 2.2}
  - {id: lockers_south, from_m: [-4.0, 2.0], to_m: [0.0, 2.0], height_m: 3.0}
  - {id: lockers_west, from_m: [-4.0, 2.0], to_m: [-4.0, 8.0], height_m: 3.0}
  - {id: lockers_north, from_m: [-4.0, 8.0], to_m: [0.0, 8.0], height_m: 3.0}
doors:
  - {id: door_south, hinge_m: [0.0, 3.0], closed_toward_deg: 90, width_m: 0.9, height_m: 2.1, opens: ccw,
     opening_limit_deg: 90, stiffness_n_per_m: 200, damping_n_s_per_m: 20}
  - {id: door_north, hinge_m: [0.0, 5.5], closed_toward_deg: 90, width_m: 0.9, height_m: 2.1, opens: ccw,
     opening_limit_deg: 90, stiffness_n_per_m: 300, damping_n_s_per_m: 20}
mirrors:
  - {id: mirror_east, from_m: [9.98, 1.5], to_m: [9.98, 4.5], bottom_m: 0.3, top_m: 2.2}
pillars:
  - {id: pillar_1, center_m: [3.0, 4.0], radius_m: 0.3, height_m: 3.0}
  - {id: pillar_2, center_m: [7.0, 4.0], radius_m: 0.3, height_m: 3.0}
