# The short session of the rostest (tests/ros/session.test): one reachable wall touch, a
# pause with no target, one unreachable wall. Actions are indices into
# scenarios/session_short.yaml's list, from 0. Format: cpp/sim/include/hwall/sim/scripted_targets.hpp.
name: short
scenario: ../scenarios/session_short.yaml
base_in_world_m: [0.0, 0.0, 0.84]
end_margin_s: 1.0
targets:
  - {id: 1, kind: wall, actions: [2, 3, 4, 5, 6, 7], yaw_deg: 0,
     point_m: [0.85, 0.05, 1.25], width_m: 0.6, height_range_m: [1.0, 1.5]}
  - {id: 2, kind: wall, actions: [11, 12, 13, 14], yaw_deg: 0,
     point_m: [1.05, -0.20, 1.25], width_m: 0.6, height_range_m: [1.0, 1.5]}
