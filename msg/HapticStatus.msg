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
