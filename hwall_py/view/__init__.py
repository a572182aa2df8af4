"""`hwall view`: a web viewer of a session (viser, the rig through yourdfpy), docs/viewer.md.

scene: the viewer itself (no ROS): the rig at a joint state, the target, the board's
  reference, the tracked user, the controller's mode, normal force and door angle.
ros_source: feeds a scene live from ROS topics.
"""
