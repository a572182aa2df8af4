<launch>
  <!-- A haptic session on the simulated rig: the simulator (arm, board, the scripted user),
       the haptic controller and the scripted VR side (sessions/*.yaml: the virtual walls and
       doors, when each is active). Everything runs on the simulator's /clock; the launch
       ends when the session does (the target source is required and stops at its end).
       Usage:
         roslaunch hwall session.launch                                   # the demo session
         roslaunch hwall session.launch session:=$(rospack find hwall)/sessions/short.yaml
         roslaunch hwall session.launch real_time_factor:=0               # as fast as it goes
         roslaunch hwall session.launch session:=/any/folder/my_session.yaml
       The session file alone names the user's scenario (its `scenario:`, relative to the
       session file): the simulator and the target source both read it from there. -->
  <arg name="session" default="$(find hwall)/sessions/demo.yaml" doc="the session file (it names its scenario)"/>
  <arg name="map" default="$(find hwall)/maps/iiwa7_board_roll_fixed.hwmap" doc="the reachability map"/>
  <arg name="urdf" default="$(find hwall)/description/hwall_rig.urdf"/>
  <arg name="real_time_factor" default="1.0" doc="sim seconds per wall second; 0 = as fast as possible"/>
  <arg name="time_step_s" default="0.001" doc="physics step = joint state period = controller tick"/>
  <arg name="camera" default="false" doc="simulate the depth camera too"/>
  <arg name="tracking" default="truth"
       doc="where /hwall/user comes from: truth (the simulator's, as before) or camera (hwall_tracker_node on the simulated Kinect; the camera is switched on and the truth moves to /hwall/sim/user_truth)"/>
  <arg name="tracker_config" default="$(find hwall)/launch_ros1/config/tracker.yaml"/>
  <arg name="sim_config" default="$(find hwall)/launch_ros1/config/sim.yaml"/>
  <arg name="controller_config" default="$(find hwall)/launch_ros1/config/controller.yaml"/>
  <arg name="lockstep_timeout_s" default="0.05" doc="wall time a step waits for the controller's command; 0: free-running"/>
  <arg name="required" default="true" doc="end the launch when the session ends (a rostest sets false)"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="hwall" type="hwall_sim_node" name="sim" output="screen" required="true">
    <rosparam command="load" file="$(arg sim_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="session_path" value="$(arg session)"/>
    <param name="camera/enabled" value="$(eval str(arg('camera')).lower() == 'true' or arg('tracking') == 'camera')"/>
    <!-- tracking:=camera: the tracker publishes /hwall/user; the simulator's truth goes aside. -->
    <remap if="$(eval arg('tracking') == 'camera')" from="/hwall/user" to="/hwall/sim/user_truth"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="time_step_s" value="$(arg time_step_s)"/>
    <!-- Lockstep: each physics step waits (up to this wall time) for the controller's answer
         to the last state, so that a busy machine slows the session down instead of delaying
         the torque loop (free-running, a few ms of delay made the wrist oscillate). It also
         keeps the brakeless arm from falling while the controller connects: until the first
         command, every step waits the whole timeout. 0: free-running. -->
    <param name="lockstep_timeout_s" value="$(arg lockstep_timeout_s)"/>
  </node>

  <node pkg="hwall" type="hwall_controller_node" name="controller" output="screen" required="true">
    <rosparam command="load" file="$(arg controller_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="map_path" value="$(arg map)"/>
    <param name="tick_s" value="$(arg time_step_s)"/>
    <param name="observer/sample_frequency_Hz" value="$(eval 1.0 / float(arg('time_step_s')))"/>
  </node>

  <node pkg="hwall" type="hwall_target_source_node" name="target_source" output="screen"
        required="$(arg required)">
    <param name="session_path" value="$(arg session)"/>
  </node>

  <node if="$(eval arg('tracking') == 'camera')" pkg="hwall" type="hwall_tracker_node" name="tracker" output="screen">
    <rosparam command="load" file="$(arg tracker_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
  </node>
</launch>
