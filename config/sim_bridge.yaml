# Defaults of sim_bridge_node (node name sim_bridge), in ros__parameters form:
#   sim_bridge_node --ros-args --params-file config/sim_bridge.yaml -p scenario:=ball_align
# Every value here is also the built-in default; see docs/sim_node.md for the semantics.
sim_bridge:
  ros__parameters:
    scenario: plane_friction    # name in config/scenarios/, or a path to a scenario YAML
    joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]  # order of /effort_commands
    lockstep: true              # each step waits for the command answering the latest state
    command_timeout: 0.2        # s without a valid command -> position hold (wall s in lockstep, sim s otherwise)
    publish_rate: 1000.0        # Hz of /joint_states, /wrist_ft, ground truth; must divide 1000
    seed: 0                     # sensor noise seed
    gui: false                  # PyBullet GUI window (needs a display)
    publish_ground_truth: true  # /sim/contact_wrench and /sim/surface_normal
    realtime_factor: 1.0        # sim s per wall s when stepping on the wall clock
    resync_window: 0.02         # s of quiet command stream before lockstep resumes after hold/start/reset
    diagnostics_rate: 2.0       # Hz (wall) of /diagnostics
    use_sim_time: false         # must stay false: this node publishes /clock
