# The demo session (make demo): the virtual walls and the door that the simulated user of
# scenarios/session_demo.yaml touches, and when each is active (indices into that
# scenario's action list, from 0). Geometry in the world frame, like the scenario; the
# target source (hwall_target_source_node) turns it into /hwall/target in the robot base
# frame. Format: cpp/sim/include/hwall/sim/scripted_targets.hpp.
name: demo
scenario: ../scenarios/session_demo.yaml
base_in_world_m: [0.0, 0.0, 0.84]    # iiwa_link_0 on its cart (description/hwall_rig.urdf)
end_margin_s: 1.0
targets:
  # Each wall is active from when the user heads for it (the walk and turn in front of it,
  # the VR side knows where the user goes) through the look, the reach and the push to the
  # release. The board needs the head start: it turns 30 deg between walls at 0.5 rad/s.
  - {id: 1, kind: wall, actions: [2, 3, 4, 5, 6, 7], yaw_deg: 0,
     point_m: [0.85, 0.10, 1.25], width_m: 0.6, height_range_m: [1.0, 1.5]}
  - {id: 2, kind: wall, actions: [9, 10, 11, 12, 13, 14, 15, 16], yaw_deg: -30,
     point_m: [0.80, -0.15, 1.20], width_m: 0.5, height_range_m: [1.0, 1.4]}
  - {id: 3, kind: wall, actions: [18, 19, 20, 21, 22, 23, 24, 25], yaw_deg: 0,
     point_m: [0.80, -0.05, 1.05], width_m: 0.6, height_range_m: [0.95, 1.35]}
  - {id: 4, kind: wall, actions: [27, 28, 29, 30, 31, 32, 33, 34], yaw_deg: 30,
     point_m: [0.85, 0.25, 1.40], width_m: 0.5, height_range_m: [1.15, 1.5]}
  # Out of reach (too far ahead of the robot for a board facing the user): UNREACHABLE.
  - {id: 5, kind: wall, actions: [36, 37, 38, 39, 40, 41, 42], yaw_deg: 0,
     point_m: [1.05, -0.20, 1.25], width_m: 0.6, height_range_m: [1.0, 1.5]}
  # The revolving door, from the walk up to it through the walk through and the release to
  # the lowered hand (the spring closes the door meanwhile).
  # Light damping (10 N s/m at the contact point): the controller's door closer
  # (door_max_closing_speed_mps) keeps the spring from slamming the door shut at release.
  - {id: 6, kind: door, actions: [44, 45, 46, 47, 48, 49, 50, 51], yaw_deg: 0,
     point_m: [0.85, 0.10, 1.20], hinge_m: [0.85, -0.25], width_m: 0.8,
     stiffness_N_per_m: 150.0, damping_Ns_per_m: 10.0, height_range_m: [0.9, 1.6]}
