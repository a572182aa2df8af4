# The demo session (make demo): a walk through the gym. The targets come from the VR side
# (hwall_vr_node in scenes/gym.yaml, session.launch targets:=vr) and the simulated user follows
# the virtual user of tours/gym.yaml (hwall_virtual_user), so the session lists no targets.
name: gym
scenario: ../scenarios/gym_walk.yaml
base_in_world_m: [0.0, 0.0, 0.84]
end_margin_s: 1.0
targets: []
