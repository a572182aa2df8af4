"""Markerless camera-to-robot calibration: `hwall calibrate camera` (docs/tracking.md, "Camera calibration").

extrinsics.py  the calibration file the launch files read (camera_calibration:=FILE)
views.py       a set of captured views (clouds, joint states, the guess) as an .npz
capture.py     moving the arm through the poses and capturing the views over ROS
cli.py         the command's arguments and run
The registration itself is C++ (hwall/tracking/camera_calibration.hpp, hwall_py._core.calibrate_camera).
"""
