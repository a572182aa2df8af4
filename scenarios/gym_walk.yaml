# The simulated user's body for the gym walk (sessions/gym.yaml, make demo): it stands at the
# room's station (session.launch station_in_world, the VR node's) and waits; the virtual user
# (hwall_virtual_user, tours/gym.yaml) drives it live on /hwall/sim/user_command (looks, reaches,
# pushes), cutting this stand short. Its length caps the session.
name: gym_walk
start: {x_m: 1.3, y_m: 0.0, yaw_deg: 180}   # the station, facing the robot (-x)
actions:
  - stand: {duration_s: 75.0}
