"""The VR side (issue 14): the virtual building, the avatar, touch intent and redirection.

scene: scenes/*.yaml, the building in vr_world (walls, revolving doors, mirrors, pillars).
geometry: planar poses, segments and rays.
avatar: the avatar's pose driven by a joystick, blocked by walls; the room rides with it.
intent: which wall or door the user is about to touch, and where (gaze and palm).
redirection: the wall's yaw snapped to the map's samples, turned in gradually within
  published rotation/translation-gain thresholds; the touch's servability.
node: the rospy node hwall_vr_node (docs/vr.md).
"""
