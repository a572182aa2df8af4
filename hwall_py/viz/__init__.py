"""What the viewers show, computed without ROS or a GUI (RViz's markers node, scripts/hwall_rviz_markers).

map_slice: the reachable part of the active wall's plane, from the runtime lookup.
"""
