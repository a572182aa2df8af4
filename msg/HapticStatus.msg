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
# The controller's deadline monitor (HapticController status().timing): its own updates.
float64 period_s                      # last measured period between robot states (stamps), s
uint32 late_periods                   # periods longer than the tick (a late or lost state), since start
float64 work_max_s                    # longest measured work of one tick (state in -> command out), s
uint32 deadline_misses                # ticks whose work exceeded the deadline, since start
# The safety monitors (speed and separation against the user's hand; goal progress).
bool goal_stalled                     # the board has not reached its goal and is not moving toward it
float64 hand_separation_m             # distance board to tracked hand, m; -1 if the hand is not tracked
float64 ssm_speed_limit_mps           # the board's speed limit toward the hand from that separation, m/s
bool hand_first_brake                 # the board stopped: the tracked hand will reach the wall before it (waits until the hand stops)
bool hand_lost_hold                   # the board stopped: the hand was lost (confidence 0) while the board was slowed for it
# The node's state watchdog (hwall_controller_node ~state_timeout_s) and its hand-overs.
bool state_stream_lost                # no /iiwa/joint_states for longer than ~state_timeout_s
float64 state_gap_s                   # how long the stream has been silent when lost, s; else 0
uint32 targets_dropped                # targets replaced by newer ones before the control thread took them
