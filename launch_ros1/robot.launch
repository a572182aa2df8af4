<launch>
  <!-- hwall on a real KUKA LBR iiwa 7 R800: the haptic controller, the depth-camera tracker,
       the targets (the VR side, a Unity scene or a timed script) and the map server, against the
       robot's driver and the lab's depth camera. Nothing here starts the robot's driver: bring it
       up first (iiwa_ros: roslaunch iiwa_driver iiwa_bringup.launch, in TorqueController mode).
       The checklist before the first run: docs/real_robot.md.
       Usage:
         roslaunch hwall robot.launch                                # DRY RUN (the default): nothing moves
         roslaunch hwall robot.launch dry_run:=false first_run:=true # low gains, slow limits
         roslaunch hwall robot.launch dry_run:=false targets:=vr     # the VR side (docs/vr.md)
         roslaunch hwall robot.launch camera:=kinect2                # or kinect1 (default), realsense, none
         roslaunch hwall robot.launch camera_pose:="1.2 0.9 1.1 -2.3 0.35 0"   # the camera in iiwa_link_0
         roslaunch hwall robot.launch camera_calibration:=$HOME/camera.yaml  # ... as `hwall calibrate camera` found it
         roslaunch hwall robot.launch rviz:=true                     # and RViz; `hwall view` for the browser
         roslaunch hwall robot.launch record:=true bag:=$HOME/runs/s1.bag  # and a rosbag, which hwall report reads

       The torque command: the controller publishes std_msgs/Float64MultiArray, one torque per
       joint in the order of the driver's joint_states, remapped to command_topic (iiwa_ros's
       TorqueController: /iiwa/TorqueController/command, joints iiwa_joint_1..7). In KUKA's FRI
       torque mode the robot adds its own gravity compensation: robot_compensates_gravity:=true
       (the default here) takes g(q) out of the command. In a dry run the command is then ZERO;
       with robot_compensates_gravity:=false it is g(q) alone. -->

  <!-- The rig and its map. -->
  <arg name="urdf" default="$(find hwall)/description/hwall_rig.urdf" doc="the rig's URDF (hwall urdf: your tool and board)"/>
  <arg name="map" default="$(find hwall)/maps/iiwa7_board_roll_fixed.hwmap" doc="the reachability map built from that URDF (hwall map build)"/>
  <arg name="controller_config" default="$(find hwall)/launch_ros1/config/controller.yaml"/>
  <arg name="first_run_config" default="$(find hwall)/launch_ros1/config/robot_first_run.yaml"/>
  <arg name="tracker_config" default="$(find hwall)/launch_ros1/config/tracker.yaml"/>

  <!-- The controller against the driver. -->
  <arg name="dry_run" default="true" doc="true: everything is computed, the command is only gravity compensation (ZERO with robot_compensates_gravity): the board does not move"/>
  <arg name="robot_compensates_gravity" default="true" doc="true: the robot adds g(q) itself (KUKA FRI torque mode); false: the command includes g(q) (a driver that applies the torque as it is)"/>
  <arg name="first_run" default="false" doc="true: low gains and slow limits on top of controller_config (first_run_config)"/>
  <arg name="period_s" default="0.001" doc="the driver's state period = the controller's tick (FRI send period, iiwa_ros control_freq and joint_state_controller publish_rate: 1 kHz)"/>
  <arg name="state_topic" default="/iiwa/joint_states" doc="the driver's sensor_msgs/JointState (position, velocity, effort = measured joint torque)"/>
  <arg name="command_topic" default="/iiwa/TorqueController/command" doc="the driver's std_msgs/Float64MultiArray joint torque command"/>

  <!-- The depth camera: a preset per model (points topic, optical frame, image size, tf root);
       each can be given alone. camera_driver:=false: the driver runs elsewhere. -->
  <arg name="camera" default="kinect1" doc="kinect1 (openni or freenect) | kinect2 (iai_kinect2) | realsense (realsense2_camera) | none (no tracker)"/>
  <arg name="camera_driver" default="true" doc="start the camera's driver here"/>
  <arg name="kinect1_driver" default="openni" doc="camera:=kinect1 only: openni (openni_launch) or freenect (freenect_launch)"/>
  <arg name="camera_pose" default="" doc="'x y z yaw pitch roll' (m, rad) of camera_root in the base frame iiwa_link_0: a static tf; empty: another node publishes it (a calibration)"/>
  <arg name="camera_calibration" default="" doc="a file of `hwall calibrate camera -o FILE`: its camera_root in iiwa_link_0 as a static tf (camera_pose is then not used)"/>
  <arg name="points_topic" default="$(eval {'kinect1': '/camera/depth/points', 'kinect2': '/kinect2/sd/points', 'realsense': '/camera/depth/points', 'none': ''}[camera])"
       doc="the organised sensor_msgs/PointCloud2 the tracker reads"/>
  <arg name="camera_frame" default="$(eval {'kinect1': 'camera_depth_optical_frame', 'kinect2': 'kinect2_ir_optical_frame', 'realsense': 'camera_depth_optical_frame', 'none': ''}[camera])"
       doc="the cloud's frame_id"/>
  <arg name="camera_width" default="$(eval {'kinect1': 640, 'kinect2': 512, 'realsense': 640, 'none': 0}[camera])" doc="the organised cloud's width, px"/>
  <arg name="camera_height" default="$(eval {'kinect1': 480, 'kinect2': 424, 'realsense': 480, 'none': 0}[camera])" doc="... and height"/>
  <arg name="camera_root" default="$(eval {'kinect1': 'camera_link', 'kinect2': 'kinect2_link', 'realsense': 'camera_link', 'none': ''}[camera])"
       doc="the camera driver's tf root, which camera_pose places"/>

  <!-- Who makes the targets, as in session.launch: vr = the VR side (hwall_vr_node, docs/vr.md);
       unity = a Unity scene (hwall_unity_bridge, docs/unity_bridge.md); script = a timed list of
       walls and doors (hwall_target_script, sessions/robot_bringup.yaml). -->
  <arg name="targets" default="script" doc="script | vr | unity"/>
  <arg name="script" default="$(find hwall)/sessions/robot_bringup.yaml" doc="targets:=script only: the timed targets"/>
  <arg name="scene" default="$(find hwall)/scenes/test.yaml" doc="targets:=vr only: the scene file"/>
  <arg name="station_in_world" default="[1.3, 0.0, 180.0]" doc="targets:=vr only: the user's spot in the room [x, y, yaw_deg]"/>
  <arg name="gaze_source" default="none" doc="targets:=vr only: head_pose (/hwall/head_pose from the HMD, base frame) or none (palm only)"/>
  <arg name="unity_host" default="127.0.0.1" doc="targets:=unity only: the bridge's UDP address"/>
  <arg name="unity_port" default="5005" doc="targets:=unity only: the bridge's UDP port"/>

  <!-- What to watch. -->
  <arg name="map_server" default="true" doc="serve the map: /map/query and its lines on /hwall/markers"/>
  <arg name="publish_tf" default="true" doc="robot_state_publisher on the rig's URDF (board and tool included) from state_topic; false if the driver's own publishes the arm (iiwa_ros does: docs/real_robot.md)"/>
  <arg name="rviz" default="false" doc="RViz (launch_ros1/rviz/hwall.rviz)"/>

  <!-- Recording: the report's streams (hwall_py/session/bag.py REPORT_TOPICS: status, target;
       a real robot has no /hwall/sim/truth, so the report is the controller's own view), the
       tracked user, the driver's states and the commands sent to it, and tf. The report of the
       bag (hwall report with the bag option) is written beside it (docs/session_report.md). The folder
       must exist (rosbag does not create it). -->
  <arg name="record" default="false" doc="record the session's topics to a rosbag (hwall report --bag reports it)"/>
  <arg name="bag" default="$(optenv ROS_HOME /tmp)/hwall_robot.bag" doc="the bag record:=true writes; the report goes to its folder"/>
  <arg name="record_topics" default="/hwall/status /hwall/target /hwall/user $(arg state_topic) $(arg command_topic) /tf /tf_static"/>

  <!-- rosbag record's subscriber queues hold 100 messages (0.1 s of the 1 kHz truth and joint
       states): a recorder the scheduler starves for longer drops messages and the bag's report
       no longer equals the live one. nice -n -10 gives it the CPU first where that is allowed
       (root); elsewhere nice says it cannot and runs it at the normal priority. -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="record" output="log" launch-prefix="nice -n -10"
        args="--tcpnodelay --buffsize=1024 --output-name=$(arg bag) $(arg record_topics)"/>

  <!-- The robot's clock, not a simulator's. -->
  <param name="/use_sim_time" value="false"/>

  <node pkg="hwall" type="hwall_controller_node" name="controller" output="screen" required="true">
    <rosparam command="load" file="$(arg controller_config)"/>
    <rosparam if="$(arg first_run)" command="load" file="$(arg first_run_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="map_path" value="$(arg map)"/>
    <param name="dry_run" value="$(arg dry_run)"/>
    <param name="robot_compensates_gravity" value="$(arg robot_compensates_gravity)"/>
    <!-- The tick and the periods that depend on it (tick_s <= late_period_s <= max_period_s;
         the observer's gains times max_period_s below 1: the node names a broken relation). -->
    <param name="tick_s" value="$(arg period_s)"/>
    <param name="observer/sample_frequency_Hz" value="$(eval 1.0 / float(period_s))"/>
    <param name="late_period_s" value="$(eval 1.5 * float(period_s))"/>
    <param name="max_period_s" value="$(eval 2.0 * float(period_s))"/>
    <remap from="/iiwa/joint_states" to="$(arg state_topic)"/>
    <remap from="/iiwa/command/joint_torque" to="$(arg command_topic)"/>
  </node>

  <!-- The camera's driver. -->
  <group if="$(eval arg('camera_driver') and camera != 'none')">
    <include if="$(eval camera == 'kinect1' and kinect1_driver == 'openni')" file="$(find openni_launch)/launch/openni.launch">
      <arg name="depth_registration" value="false"/>
    </include>
    <include if="$(eval camera == 'kinect1' and kinect1_driver == 'freenect')" file="$(find freenect_launch)/launch/freenect.launch">
      <arg name="depth_registration" value="false"/>
    </include>
    <include if="$(eval camera == 'kinect2')" file="$(find kinect2_bridge)/launch/kinect2_bridge.launch">
      <arg name="publish_tf" value="true"/>
    </include>
    <!-- RealSense: the depth image at 640 x 480, made an organised cloud by depth_image_proc
         (the driver's own cloud is unorganised by default). -->
    <include if="$(eval camera == 'realsense')" file="$(find realsense2_camera)/launch/rs_camera.launch">
      <arg name="depth_width" value="640"/>
      <arg name="depth_height" value="480"/>
      <arg name="depth_fps" value="30"/>
    </include>
    <node if="$(eval camera == 'realsense')" pkg="nodelet" type="nodelet" name="realsense_points"
          args="standalone depth_image_proc/point_cloud_xyz">
      <remap from="camera_info" to="/camera/depth/camera_info"/>
      <remap from="image_rect" to="/camera/depth/image_rect_raw"/>
      <remap from="points" to="/camera/depth/points"/>
    </node>
  </group>

  <!-- Where the camera is: its tf root in the robot base (measured, or a calibration's). -->
  <node if="$(eval camera != 'none' and camera_pose != '' and camera_calibration == '')" pkg="tf2_ros"
        type="static_transform_publisher" name="camera_pose" args="$(arg camera_pose) iiwa_link_0 $(arg camera_root)"/>
  <node if="$(eval camera != 'none' and camera_calibration != '')" pkg="hwall" type="hwall_camera_pose"
        name="camera_pose" args="$(arg camera_calibration)" required="true"/>

  <node if="$(eval camera != 'none')" pkg="hwall" type="hwall_tracker_node" name="tracker" output="screen">
    <rosparam command="load" file="$(arg tracker_config)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
    <param name="camera_frame" value="$(arg camera_frame)"/>
    <param name="expected_width" value="$(arg camera_width)"/>
    <param name="expected_height" value="$(arg camera_height)"/>
    <remap from="/camera/depth/points" to="$(arg points_topic)"/>
    <remap from="/iiwa/joint_states" to="$(arg state_topic)"/>
  </node>

  <node if="$(eval targets == 'script')" pkg="hwall" type="hwall_target_script" name="target_script" output="screen">
    <param name="script" value="$(arg script)"/>
  </node>
  <node if="$(eval targets == 'vr')" pkg="hwall" type="hwall_vr_node" name="vr" output="screen">
    <param name="scene" value="$(arg scene)"/>
    <param name="map_path" value="$(arg map)"/>
    <rosparam param="station_in_world" subst_value="true">$(arg station_in_world)</rosparam>
    <param name="gaze_source" value="$(arg gaze_source)"/>
  </node>
  <node if="$(eval targets == 'unity')" pkg="hwall" type="hwall_unity_bridge" name="unity_bridge" output="screen">
    <param name="host" value="$(arg unity_host)"/>
    <param name="port" value="$(arg unity_port)"/>
  </node>

  <include if="$(arg map_server)" file="$(find hwall)/launch_ros1/map_server.launch">
    <arg name="map" value="$(arg map)"/>
    <arg name="urdf" value="$(arg urdf)"/>
  </include>

  <!-- The rig's frames (board and tool included) for RViz, `hwall view` and the tracker's
       debugging; the robot's own joint states drive them. The rig's description is
       /hwall/robot_description, not the global one the robot's driver may have set (iiwa_ros
       does, from its own URDF). -->
  <group ns="hwall">
    <param if="$(eval arg('publish_tf') or arg('rviz'))" name="robot_description" textfile="$(arg urdf)"/>
    <node if="$(arg publish_tf)" pkg="robot_state_publisher" type="robot_state_publisher" name="rig_state_publisher">
      <remap from="joint_states" to="$(arg state_topic)"/>
    </node>
    <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find hwall)/launch_ros1/rviz/hwall.rviz"/>
  </group>
  <node if="$(arg rviz)" pkg="hwall" type="hwall_rviz_markers" name="rviz_markers" output="screen">
    <param name="map_path" value="$(arg map)"/>
  </node>
</launch>
