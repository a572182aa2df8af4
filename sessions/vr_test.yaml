# The VR side's rostest (tests/ros/vr_node.test): the simulator plays scenarios/vr_test.yaml;
# the targets come from hwall_vr_node (session.launch targets:=vr), so the session lists none.
name: vr_test
scenario: ../scenarios/vr_test.yaml
base_in_world_m: [0.0, 0.0, 0.84]
end_margin_s: 1.0
targets: []
