"""One haptic session of the simulated rig, recorded and reported (`make demo`).

- record: the Recording (compact numpy columns of /hwall/status, /hwall/sim/truth and
  /hwall/target, saved as .npz) and the rospy Recorder that fills it;
- report: per-touch figures from a Recording, the summary table and the plots;
- run: starts the session's launch file, records it and writes the report.

Only record.Recorder and run need ROS; a saved recording is reported without it.
"""
