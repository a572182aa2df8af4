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
  <arg name="sim_config" default="$(find hwall)/launch_ros1/config/sim.yaml"/>
  <arg name="controller_config" default="$(find hwall)/launch_ros1/config/controller.yaml"/>
  <arg name="lockstep_timeout_s" default="0.05" doc="wall time a step waits for the controller's command; 0: free-running"/>
  <arg name="required" default="true" doc="end the launch when the session ends (a rostest sets false)"/>
  <!-- Who makes the targets: script = the session file's scripted targets (hwall_target_source_node,
       the default this session); vr = the VR side (hwall_vr_node, docs/vr.md) in the scene below,
       driven by /joy, /hwall/user and the simulator's head orientation. -->
  <arg name="targets" default="script" doc="script | vr"/>
  <arg name="scene" default="$(find hwall)/scenes/test.yaml" doc="targets:=vr only: the scene file"/>
  <arg name="station_in_world" default="[1.3, 0.0, 180.0]" doc="targets:=vr only: the user's spot in the room [x, y, yaw_deg]"/>
  <arg name="vr_end_s" default="0" doc="targets:=vr only: the VR node's end (sim s; 0: never)"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="hwall" type="hwall_sim_node" name="sim" output="screen" required="true">
    <rosparam command="load" file="$(arg sim_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="session_path" value="$(arg session)"/>
    <param name="camera/enabled" value="$(arg camera)"/>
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

  <node if="$(eval targets == 'script')" pkg="hwall" type="hwall_target_source_node" name="target_source"
        output="screen" required="$(arg required)">
    <param name="session_path" value="$(arg session)"/>
  </node>

  <node if="$(eval targets == 'vr')" pkg="hwall" type="hwall_vr_node" name="vr" output="screen"
        required="$(arg required)">
    <param name="scene" value="$(arg scene)"/>
    <param name="map_path" value="$(arg map)"/>
    <rosparam param="station_in_world" subst_value="true">$(arg station_in_world)</rosparam>
    <param name="end_s" value="$(arg vr_end_s)"/>
    <param name="gaze_source" value="sim_truth"/>
  </node>
</launch>
