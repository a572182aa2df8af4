<launch>
  <!-- The simulated rig: hwall_sim_node publishes /clock, /iiwa/joint_states, /hwall/sim/truth
       (with a user), /camera/depth/points and the camera's /tf_static (with the camera), and
       takes /iiwa/command/joint_torque. Every node of this launch runs on its sim time.
       Without a controller sending torques the arm gets zero torque and sags onto its
       joint limits. Usage:
         roslaunch hwall sim.launch                                  # real time, default scenario
         roslaunch hwall sim.launch real_time_factor:=0              # as fast as the machine allows
         roslaunch hwall sim.launch scenario:=$(rospack find hwall)/scenarios/push_door.yaml
         roslaunch hwall sim.launch scenario:="" camera:=false       # the arm alone -->
  <arg name="urdf" default="$(find hwall)/description/hwall_rig.urdf"/>
  <arg name="config" default="$(find hwall)/launch_ros1/config/sim.yaml"/>
  <arg name="scenario" default="$(find hwall)/scenarios/reach_and_push_wall.yaml"
       doc="the simulated user's scenario file; empty for no user"/>
  <arg name="camera" default="true" doc="simulate the depth camera"/>
  <arg name="tracking" default="truth"
       doc="where /hwall/user comes from: truth (the simulator's, as before) or camera (hwall_tracker_node on the simulated Kinect; the camera is switched on and the truth moves to /hwall/sim/user_truth)"/>
  <arg name="tracker_config" default="$(find hwall)/launch_ros1/config/tracker.yaml"/>
  <arg name="camera_pose_error_m" default="" doc="the simulated camera's mounting error, [x, y, z] m in its optical frame (empty: sim.yaml's, zero): it renders from the nominal pose times the error, tf carries the nominal one"/>
  <arg name="camera_pose_error_rad" default="" doc="... and its rotation, a rotation vector [rx, ry, rz] rad (empty: sim.yaml's, zero)"/>
  <arg name="camera_calibration" default="" doc="a file of `hwall calibrate camera -o FILE`: the camera's pose on tf from it instead of the simulator's nominal one"/>
  <arg name="real_time_factor" default="1.0" doc="1 = real time, 0 = as fast as possible"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="hwall" type="hwall_sim_node" name="sim" output="screen" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="scenario_path" value="$(arg scenario)"/>
    <param name="camera/enabled" value="$(eval str(arg('camera')).lower() == 'true' or arg('tracking') == 'camera')"/>
    <rosparam if="$(eval camera_pose_error_m != '')" param="camera/pose_error_m" subst_value="true">$(arg camera_pose_error_m)</rosparam>
    <rosparam if="$(eval camera_pose_error_rad != '')" param="camera/pose_error_rad" subst_value="true">$(arg camera_pose_error_rad)</rosparam>
    <param name="camera/publish_tf" value="$(eval camera_calibration == '')"/>
    <!-- tracking:=camera: the tracker publishes /hwall/user; the simulator's truth goes aside. -->
    <remap if="$(eval arg('tracking') == 'camera')" from="/hwall/user" to="/hwall/sim/user_truth"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
  </node>

  <node if="$(eval arg('tracking') == 'camera')" pkg="hwall" type="hwall_tracker_node" name="tracker" output="screen">
    <rosparam command="load" file="$(arg tracker_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
  </node>
  <!-- The camera's pose from a calibration (hwall calibrate camera) instead of the simulator's. -->
  <node if="$(eval camera_calibration != '')" pkg="hwall" type="hwall_camera_pose" name="camera_pose"
        args="$(arg camera_calibration)" required="true"/>
</launch>
