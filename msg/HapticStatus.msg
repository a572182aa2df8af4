# The controller's state, for the VR side, the viewer and the logs (100 Hz or more).
uint8 IDLE = 0
uint8 APPROACH = 1
uint8 HOLD = 2
uint8 DOOR = 3
uint8 UNREACHABLE = 4
uint8 SAFE_STOP = 5

Header header
uint8 mode
uint32 target_id                      # the target this status refers to
bool reachable
int32 sample_index
float64 redirection_rad               # rotation of the virtual scene about world z (see map lookup)
geometry_msgs/Wrench wrench_panel     # estimated external wrench on the board, panel frame, N and N m
float64 normal_force_n                # f_perp: push along the board normal, positive into the board
float64 door_angle_rad
string fault                          # empty when healthy; otherwise what is wrong and why the arm holds
float64 normal_force_static_n         # f_perp from the baseline static estimator, for comparison
bool in_contact                       # f_perp passed the contact threshold (until release)
bool board_arrived                    # the board is at rest at its goal (within 2 mm)
geometry_msgs/Pose panel_pose         # measured pose of the panel (forward kinematics), base frame
geometry_msgs/Pose panel_reference    # where the controller wants the panel, base frame
float64 panel_speed_mps               # measured speed of the panel centre
float64 door_displacement_m           # dx: arc displacement of the door at the contact point
float64 contact_time                  # state time (s) of the last contact onset; -1 if none
