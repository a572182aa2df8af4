# sessions/camera_calibration.yaml's user: stands aside, well away from the arm (the
# calibration ignores what lies beyond its first gate of the robot), for ten minutes.
name: camera_calibration
body: {height_m: 1.75}
start: {x_m: 2.6, y_m: -1.2, yaw_deg: 180}
actions:
  - stand: {duration_s: 600}
