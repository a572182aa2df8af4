# Parameters of hwall_map_node (launch_ros1/map_server.launch).
# margin_m: s-margin of the conservative lookup, m. Leave it out to use the map's own
#           recommended margin (header field margins.lookup_margin_m).
# margin_m: 0.005
# marker_sample: orientation sample drawn on /hwall/markers (default: the middle one).
# marker_sample: 3
