name: ball_move
description: >
  Sec. VI, experiment 2: align with the yoga ball, then slide +/-15 cm along the tool x axis over it.
  Frictional contact (b_e = 100 N*s/m), joint friction and F/T noise on.
sim_bridge:
  start_joints: forward_down   # a posture of the robot profile (config/robots)
  surface:
    type: ball
    size: {radius: 0.325}
    placement:
      tilt_deg: 25.0
      tilt_axis: [0.0, 1.0, 0.0]
      depth: -0.01             # 1 cm of free space: engage, approach, contact, ramp
    contact:               # eq. (12) + lubricated skin friction (docs/sim.md)
      k_e: 506.0
      b_e: 100.0
      mu: 0.1              # kinetic, gel/lotion on skin
      mu_s: 0.15           # static
  joint_friction:            # eq. (68), Table I coefficients (the defaults)
    enabled: true
  model_mismatch:            # none here (docs/sim.md "Which realism each scenario has"): with
    com_offset: 0.0          # 3 mm / 2 mm the tilting-torque error between the velocity steps
    tool_r_off: 0.0          # exceeds Fig. 22's 0.015 N*m
  sensor:
    noise: true                # N(-0.0001, 0.0315) per axis (Sec. V-C)
phri_controller:
  attitude_law: experimental
  K: [5.0]                    # 1/s, every joint (eq. 71)
  force_ramp_rate: 0.2
  gravity_scale: 0.97
  inertia_scale_last3: 1.2
runner:                       # Sec. VI-B, experiment 2: align 10 s, then +/-1.5 cm/s along tool x
  duration: 35.0
  engage_at: 0.0
  timeline:
    - {t: 0.0,  phase: align,  force: 10.0, velocity: [0.0, 0.0]}
    - {t: 10.0, phase: slide+, velocity: [0.015, 0.0]}
    - {t: 20.0, phase: slide-, velocity: [-0.015, 0.0]}
    - {t: 30.0, phase: stop,   velocity: [0.0, 0.0]}
