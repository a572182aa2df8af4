"""`hwall view`: a web viewer of a session (a page of our own drawing with Debian's three.js,
the rig from its URDF through yourdfpy, cached), docs/viewer.md.

scene: the viewer itself (no ROS): the rig at a joint state, the target and its map slice, the
  board's reference, the tracked and true user, the VR scene's building, the controller's
  mode, normal force and door angle.
web: the page's server (HTTP and websocket, one port), the scene's node table, the panel.
ros_source: feeds a scene live from ROS topics.
target_slice: the active target's map slice (hwall_py.viz.map_slice), once per target.
replay: a session's bag as streams, and the Replay controls (`hwall view --bag`).
"""
