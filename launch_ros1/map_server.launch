<launch>
  <!-- Serves a reachability map: service /map/query (hwall/QueryReachability) and the map's
       lines on /hwall/markers for RViz. Usage:
         roslaunch hwall map_server.launch map:=/abs/path/to/map.hwmap [urdf:=/abs/path/to/robot.urdf]
       The map must have been built from that URDF (its robot.urdf_sha256), or the node refuses it. -->
  <arg name="map" doc="absolute path of the .hwmap file to serve"/>
  <arg name="urdf" default="$(find hwall)/description/hwall_rig.urdf" doc="the URDF the map was built from"/>
  <arg name="config" default="$(find hwall)/launch_ros1/config/map_server.yaml"/>
  <node pkg="hwall" type="hwall_map_node" name="map" output="screen" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="map_path" value="$(arg map)"/>
    <param name="urdf_path" value="$(arg urdf)"/>
  </node>
</launch>
