# What the VR side wants the board to be: nothing, a static wall, or a revolving door.
# All geometry in header.frame_id (the robot base, iiwa_link_0). Sent on change and at ~100 Hz.
uint8 NONE = 0
uint8 STATIC_WALL = 1
uint8 DOOR = 2

Header header
uint8 kind
uint32 target_id                      # changes whenever the VR side picks another wall or door
float64 wall_yaw_rad                  # yaw of the wall's user-facing normal in the base frame
int32 sample_index                    # orientation sample the VR side snapped to; -1: controller snaps
geometry_msgs/Point contact_point_m   # predicted contact point on the wall plane

# Door only (kind == DOOR): a vertical hinge axis through hinge_point_m.
geometry_msgs/Point hinge_point_m
float64 door_width_m
float64 door_stiffness_n_per_m        # k in f = k * dx (paper, eq. 2)
float64 door_damping_n_s_per_m
