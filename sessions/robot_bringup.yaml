# Targets for the first runs on the real robot (roslaunch hwall robot.launch targets:=script;
# format: hwall_py/session/target_script.py). Walls in the base frame (iiwa_link_0) near the
# home pose (0, 30, 0, -90, 0, -30, 0) deg, whose panel is at (0.805, 0, 0.487) m facing +x:
# the board moves a few centimetres to each (all REACHABLE on maps/iiwa7_board_roll_fixed.hwmap:
# `hwall map query MAP x y z --yaw-deg 0`) and waits there 15 s for a hand. Check them against
# your own map before the first run: another tool or start pose needs other points.
name: robot_bringup
targets:
  - {id: 1, kind: wall, contact_m: [0.80, 0.0, 0.50], yaw_deg: 0, start_s: 5, end_s: 20}
  - {id: 2, kind: wall, contact_m: [0.80, 0.10, 0.50], yaw_deg: 0, start_s: 25, end_s: 40}
  - {id: 3, kind: wall, contact_m: [0.80, 0.0, 0.55], yaw_deg: 0, start_s: 45, end_s: 60}
