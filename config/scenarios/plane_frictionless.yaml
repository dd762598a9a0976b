name: plane_frictionless
description: >
  Sec. IV-C: a flat, frictionless (b_e = 0) plane tilted 15 deg against the tool; no joint
  friction, no sensor noise. Align for 5 s, then slide +/-22.5 cm along the tool y axis.
tool: {r_off: 0.05, r_R: 0.08, mass: 0.3}   # m, m, kg (Fig. 2); one tool for all scenarios
sim_bridge:
  # Start pose found with `python -m sim_bridge.tools.pose_search plane --tilt 15 --axis x`:
  # tool pointing down in front of the robot, max |G_i| = 25 % of the joint's limit,
  # the +/-22.5 cm slide reachable with joint-limit margin.
  start_joints:
    right_s0: -0.6790
    right_s1: -0.9705
    right_e0: 2.0430
    right_e1: 2.0352
    right_w0: -0.7084
    right_w1: 1.4468
    right_w2: 0.0220
  surface:
    type: plane
    size: {length: 1.2, width: 1.2, thickness: 0.05}
    placement:                 # relative to the tool at start_joints
      tilt_deg: 15.0           # tool z vs. inward normal
      tilt_axis: [1.0, 0.0, 0.0]
      depth: 0.001             # sphere 1 mm inside the surface
    contact: {k_e: 506.0, b_e: 0.0}
  joint_friction: {enabled: false}
  sensor: {noise: false}
phri_controller:              # Sec. IV-C: the frictionless law (eqs. 25-36), Table I gains, exact model
  attitude_law: frictionless
  force_ramp_rate: 2.0        # 1/s: the desired force reaches 10 N within the 5 s alignment phase
runner:                       # Sec. IV-C timeline
  duration: 40.0
  engage_at: 0.0
  timeline:
    - {t: 0.0,  phase: align,  force: 10.0, velocity: [0.0, 0.0]}
    - {t: 5.0,  phase: slide+, velocity: [0.0, 0.015]}
    - {t: 20.0, phase: slide-, velocity: [0.0, -0.015]}
    - {t: 35.0, phase: stop,   velocity: [0.0, 0.0]}
