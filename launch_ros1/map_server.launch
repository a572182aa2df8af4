<launch>
  <!-- Serves a reachability map: service /map/query (hwall/QueryReachability) and the map's
       lines on /hwall/markers for RViz. Usage:
         roslaunch hwall map_server.launch map:=/abs/path/to/map.hwmap -->
  <arg name="map" doc="absolute path of the .hwmap file to serve"/>
  <arg name="config" default="$(find hwall)/launch_ros1/config/map_server.yaml"/>
  <node pkg="hwall" type="hwall_map_node" name="map" output="screen" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="map_path" value="$(arg map)"/>
  </node>
</launch>
