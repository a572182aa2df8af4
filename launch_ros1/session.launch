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
         roslaunch hwall session.launch record:=true bag:=/tmp/my_session.bag    # a rosbag too
         roslaunch hwall session.launch rviz:=true                        # and RViz (launch_ros1/rviz/hwall.rviz)
         roslaunch hwall session.launch view:=true                        # and the web viewer (docs/viewer.md;
                                                                          # it prints its URL)
         roslaunch hwall session.launch targets:=unity                    # targets from a Unity scene
                                                                          # (docs/unity_bridge.md), not the script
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
  <arg name="camera_pose_error_m" default="" doc="the simulated camera's mounting error, [x, y, z] m in its optical frame (empty: sim.yaml's, zero): it renders from the nominal pose times the error, tf carries the nominal one"/>
  <arg name="camera_pose_error_rad" default="" doc="... and its rotation, a rotation vector [rx, ry, rz] rad (empty: sim.yaml's, zero)"/>
  <arg name="camera_calibration" default="" doc="a file of `hwall calibrate camera -o FILE`: the camera's pose on tf from it instead of the simulator's nominal one"/>
  <arg name="sim_config" default="$(find hwall)/launch_ros1/config/sim.yaml"/>
  <arg name="controller_config" default="$(find hwall)/launch_ros1/config/controller.yaml"/>
  <arg name="lockstep_timeout_s" default="0.05" doc="wall time a step waits for the controller's command; 0: free-running"/>
  <arg name="required" default="true" doc="end the launch when the session ends (a rostest sets false)"/>
  <arg name="record" default="false" doc="record the session's topics to a rosbag (hwall report --bag reports it)"/>
  <arg name="bag" default="$(optenv ROS_HOME /tmp)/hwall_session.bag" doc="the bag record:=true writes"/>
  <!-- What record:=true records: the report's streams (status, truth, target: hwall_py/session/bag.py
       REPORT_TOPICS; tests/python/test_session_bag.py holds this list to them) and, for replay, the
       joints, the user and tf. -->
  <arg name="record_topics" default="/hwall/status /hwall/sim/truth /hwall/target /iiwa/joint_states /hwall/user /tf /tf_static"/>
  <arg name="rviz" default="false" doc="show the session in RViz (launch_ros1/rviz/hwall.rviz)"/>
  <arg name="view" default="false" doc="show the session in the web viewer (hwall view, docs/viewer.md); it prints its URL"/>
  <arg name="view_port" default="8080" doc="view:=true only: the viewer's port (served on 127.0.0.1)"/>
  <arg name="unity_host" default="127.0.0.1" doc="targets:=unity only: the bridge's UDP address (another one accepts any host that greets)"/>
  <arg name="unity_port" default="5005" doc="targets:=unity only: the bridge's UDP port (the Unity scene's Port)"/>
  <!-- Who makes the targets: script = the session file's scripted targets (hwall_target_source_node,
       the default this session); vr = the VR side (hwall_vr_node, docs/vr.md) in the scene below,
       driven by /joy, /hwall/user and the simulator's head orientation; unity = a Unity scene through
       hwall_unity_bridge (docs/unity_bridge.md; the session then ends with Ctrl-C). -->
  <arg name="targets" default="script" doc="script | vr | unity"/>
  <arg name="scene" default="$(find hwall)/scenes/test.yaml" doc="targets:=vr only: the scene file"/>
  <arg name="station_in_world" default="[1.3, 0.0, 180.0]" doc="targets:=vr only: the user's spot in the room [x, y, yaw_deg]"/>
  <arg name="vr_end_s" default="0" doc="targets:=vr only: the VR node's end (sim s; 0: never)"/>
  <arg name="tour" default="" doc="targets:=vr only: a tours/*.yaml file: the virtual user (hwall_virtual_user) drives /joy and the simulated user toward its goals; empty: none"/>
  <arg name="touch_log" default="" doc="with a tour: write its per-touch figures (JSON) here"/>

  <param name="/use_sim_time" value="true"/>
  <!-- For the session's report (hwall_py/session/run.py): where /hwall/user came from. -->
  <param name="/hwall/session/tracking" value="$(arg tracking)"/>

  <node pkg="hwall" type="hwall_sim_node" name="sim" output="screen" required="true">
    <rosparam command="load" file="$(arg sim_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="session_path" value="$(arg session)"/>
    <param name="camera/enabled" value="$(eval str(arg('camera')).lower() == 'true' or arg('tracking') == 'camera')"/>
    <rosparam if="$(eval camera_pose_error_m != '')" param="camera/pose_error_m" subst_value="true">$(arg camera_pose_error_m)</rosparam>
    <rosparam if="$(eval camera_pose_error_rad != '')" param="camera/pose_error_rad" subst_value="true">$(arg camera_pose_error_rad)</rosparam>
    <param name="camera/publish_tf" value="$(eval camera_calibration == '')"/>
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

  <node if="$(eval targets == 'script')" pkg="hwall" type="hwall_target_source_node" name="target_source"
        output="screen" required="$(arg required)">
    <param name="session_path" value="$(arg session)"/>
    <!-- The palm the targets are predicted from: /hwall/user (the tracker's with tracking:=camera),
         or with tracking:=truth the simulator's 1 kHz truth as before. -->
    <param name="hand_source" value="$(eval 'truth' if arg('tracking') == 'truth' else 'user')"/>
  </node>

  <node if="$(eval targets == 'vr')" pkg="hwall" type="hwall_vr_node" name="vr" output="screen"
        required="$(arg required)">
    <param name="scene" value="$(arg scene)"/>
    <param name="map_path" value="$(arg map)"/>
    <rosparam param="station_in_world" subst_value="true">$(arg station_in_world)</rosparam>
    <param name="end_s" value="$(arg vr_end_s)"/>
    <param name="gaze_source" value="sim_truth"/>
  </node>
  <!-- The simulated person of a VR session: goals in vr_world (the tour), seen through the VR node's
       vr_world -> world with its own reaction delay; it ends the session when its tour is done. -->
  <node if="$(eval targets == 'vr' and tour != '')" pkg="hwall" type="hwall_virtual_user" name="virtual_user"
        output="screen" required="$(arg required)">
    <param name="scene" value="$(arg scene)"/>
    <param name="tour" value="$(arg tour)"/>
    <rosparam param="station_in_world" subst_value="true">$(arg station_in_world)</rosparam>
    <param name="end_s" value="$(arg vr_end_s)"/>
    <param name="touch_log_path" value="$(arg touch_log)"/>
  </node>


  <!-- tcpnodelay: the 1 kHz truth is not batched late; a large buffer: nothing is dropped while
       the disk is busy. On roslaunch's SIGINT rosbag closes the bag (no .active file left). -->
  <!-- rosbag record's subscriber queues hold 100 messages (0.1 s of the 1 kHz truth and joint
       states): a recorder the scheduler starves for longer drops messages and the bag's report
       no longer equals the live one. nice -n -10 gives it the CPU first where that is allowed
       (root); elsewhere nice says it cannot and runs it at the normal priority. -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="record" output="log" launch-prefix="nice -n -10"
        args="--tcpnodelay --buffsize=1024 --output-name=$(arg bag) $(arg record_topics)"/>
  <!-- targets:=unity, a Unity scene instead of the script: the bridge takes the controller's rules and map
       from /controller (docs/unity_bridge.md). The session then ends with Ctrl-C. -->
  <node if="$(eval targets == 'unity')" pkg="hwall" type="hwall_unity_bridge" name="unity_bridge" output="screen">
    <param name="host" value="$(arg unity_host)"/>
    <param name="port" value="$(arg unity_port)"/>
  </node>

  <!-- RViz: the rig from robot_description at the simulator's /tf, and the markers node's
       target, map slice, board reference and tracked user. -->
  <param if="$(arg rviz)" name="robot_description" textfile="$(arg urdf)"/>
  <node if="$(arg rviz)" pkg="hwall" type="hwall_rviz_markers" name="rviz_markers" output="screen">
    <param name="map_path" value="$(arg map)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find hwall)/launch_ros1/rviz/hwall.rviz"/>
  <!-- The web viewer (scripts/hwall_view runs `hwall view` in the venv's Python); not required:
       a taken port ends the viewer, not the session. -->
  <node if="$(arg view)" pkg="hwall" type="hwall_view" name="view" output="screen"
        args="--port $(arg view_port) --urdf $(arg urdf)"/>
  <node if="$(eval arg('tracking') == 'camera')" pkg="hwall" type="hwall_tracker_node" name="tracker" output="screen">
    <rosparam command="load" file="$(arg tracker_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
  </node>
  <!-- The camera's pose from a calibration (hwall calibrate camera) instead of the simulator's. -->
  <node if="$(eval camera_calibration != '')" pkg="hwall" type="hwall_camera_pose" name="camera_pose"
        args="$(arg camera_calibration)" required="true"/>
</launch>
