# Ground truth from the simulator, for evaluation only: no runtime node may read it.
Header header                         # frame_id: the robot base (iiwa_link_0)
geometry_msgs/Pose head
geometry_msgs/Pose palm
geometry_msgs/Wrench contact_wrench_panel   # true contact wrench on the board, panel frame
bool in_contact
