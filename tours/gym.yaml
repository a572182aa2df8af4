# The demo's walk through the gym (scenes/gym.yaml; make demo): the virtual user's goals in
# vr_world, one after the other (format: hwall_py/vr/tour.py, docs/vr.md "The virtual user").
# The avatar starts at (5, 2) facing north; the walk goes to the partition, across to the east
# wall (beside the mirror), down to the south wall, through the hall to the south door of the
# locker room, pushes it open, and ends at the north wall. The approaches come in at 0-35 deg
# off the faces' normals, so the VR side has turns to hide (redirection) on the way.
scene: gym
reaction_s: 0.25
reach_s: 0.8
stop_m: 0.45
touches:
  - {object: partition, at_m: [6.0, 6.0, 1.25], push_N: 10, hold_s: 0.5}
  - {object: east, at_m: [10.0, 5.2, 1.30], push_N: 20, hold_s: 0.6}
  - {object: south, at_m: [7.5, 0.0, 1.10], push_N: 15, hold_s: 0.5}
  - {object: door_south, at_m: [0.0, 3.5, 1.20], push_N: 12, sweep_deg: 20, door_s: 3.0}
  - {object: north, at_m: [3.0, 8.0, 1.35], push_N: 25, hold_s: 0.6}
