# The tracked user, expressed in header.frame_id (the robot base, iiwa_link_0).
# Published by the tracker (or the simulator's scripted stand-in) at 30 Hz or more.
# In the simulated rig, until the depth-camera tracker exists, hwall_sim_node publishes it
# from the simulated user's TRUTH (~publish_user_truth, docs/simulator.md): not a measurement.
Header header
geometry_msgs/Point head_m            # centre of the head, m
geometry_msgs/Point palm_m            # centre of the tracked palm, m
geometry_msgs/Vector3 palm_velocity_mps
geometry_msgs/Vector3 palm_normal     # unit vector out of the palm; zero if unknown
float32 confidence                    # 0..1; 0 means "not tracked: ignore the positions"
