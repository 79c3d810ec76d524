# telemand default configuration (every key: docs/config.md).
# `make run` starts the daemon on this file: the ODE simulation of both sides, the scripted
# virtual operator looping scenarios/demo.yaml, the realtime clock.

instance: default          # shared memory /dev/shm/telemand.default
clock: realtime            # realtime | lockstep (simulation only, deterministic)
role: both                 # both | operator | avatar
duration_s: 0              # 0: run until SIGINT/SIGTERM
seed: 1
scenario: scenarios/demo.yaml
loop_scenario: true
mode: exo-ff               # exo-ff | exo-noff | tracker at start; telemandctl mode switches (docs/modes.md)
tracker:                   # tracker mode's hand poses, one value per channel of hands.<arm> (rad)
  avatar_right:            # SVH: thumb flex, thumb opp, index dist, index prox, middle dist, middle prox, ring, pinky, spread
    open_rad:   [0, 0, 0, 0, 0, 0, 0, 0, 0]
    closed_rad: [0.6, 0.9, 1.0, 0.6, 1.0, 0.6, 0.8, 0.8, 0.1]
  avatar_left:             # SIH: thumb flex, thumb opp, index, middle, ring+little
    open_rad:   [0, 0, 0, 0, 0]
    closed_rad: [1.0, 1.2, 1.2, 1.2, 1.2]

realtime:
  period_us: 1000
  require_rt: false        # true: refuse to run without SCHED_FIFO
  lock_memory: true
  sim: {priority: 85, cpu: -1, phase_us: 0}

backend:
  plugin: sim_ode          # libtelemand_sim_ode.so; options: docs/sim_ode.md
  options:
    virtual_human: {D_t_Ns_m: 120.0}   # a pressing human arm is well damped
    contact: {mu: 0.5}                 # hand on a table top

operator:
  feedback_gain: 2.0       # 2: the operator feels the avatar's contact force one to one (docs/control.md)
  feedback_timeout_ms: 100
  feedback_fade_s: 0.3
  hold_damping_Nms_rad: 8.0
  null_stiffness_Nm_rad: 2.0
  null_damping_Nms_rad: 0.5
  limit_avoidance:         # tau_lo and alpha (paper: t_p 10 deg, t_v 40 deg/s)
    enabled: true
    t_p_deg: 10.0
    t_v_deg_s: 40.0
    gamma_p_Nm_rad: 2.0    # tau = gamma_p (1/d_p - 1/t_p): 11.5 Nm at 5 deg from a limit
    gamma_v_Nm_rad_s: 2.0  # tau = gamma_v (1/d_v - 1/t_v): 2.9 Nm at 20 deg/s below a velocity limit
    tau_max_Nm: 20.0
  predictive_model:        # tau_la: IK of the avatar arm for the operator hand pose
    enabled: true
    velocity_cutoff_hz: 10.0
    map_lambda: 0.05
    ik: {max_iterations: 10, lambda: 0.01}
    limit_avoidance: {t_p_deg: 10.0, t_v_deg_s: 40.0, gamma_p_Nm_rad: 2.0, gamma_v_Nm_rad_s: 2.0, tau_max_Nm: 20.0}
  observer:                # beta (paper: N 512, "4th frequency (ca. 5.7 Hz)", v 163..500, 0.8 s / 1.7 s)
    enabled: true
    window_length: 512
    frequency_hz: 5.7      # bin round(5.7 * 512 * 1 ms) = 3: 5.86 Hz
    v_min: 163
    v_max: 500
    removal_time_s: 0.8
    restore_time_s: 1.7
  force_difference: {enabled: true, cutoff_hz: 2.0}   # tau_diff: lower-arm contact

avatar:
  stiffness: [1000, 1000, 1000, 60, 60, 60]   # N/m, Nm/rad (diagonal of S)
  damping: [80, 80, 80, 4, 4, 4]              # Ns/m, Nms/rad (diagonal of D)
  velocity_feedforward: 1.0
  feedforward_fade_start_N: 3.0   # contact gate of the feedforward: stable contact under link delay
  feedforward_fade_end_N: 8.0     #   (docs/control.md "Contact under delay"); 0: gate off
  command_timeout_ms: 100  # paper: hold after 100 ms without command
  init_duration_s: 3.0     # paper: 3 s linear initialisation fade
  null_stiffness_Nm_rad: 5.0
  null_damping_Nms_rad: 1.0
  safety:                  # safety stop (as the Panda's reflexes); telemandctl ack <arm> restarts
    enabled: true
    force_N: 80.0          # |force| at the hand, arm estimate or wrist sensor
    torque_fraction: 0.9   # |external joint torque| over this fraction of the joint's effort limit (Panda wrist: 10.8 Nm)
    velocity_fraction: 0.95
    filter_hz: 20.0        # low-pass of the force/torque estimates (contact impulses)
    auto_restart_s: 0      # 0: wait for telemandctl ack
    push_budget: 0.8       # the spring never commands more than 80 % of the thresholds above

#
# arms: one entry per arm thread. Each arm's model is the chain root_link -> tip_link of its URDF
# (our own URDF->KDL conversion, rt/include/telemand/rt/arm_model.hpp). root_link is the side's
# COMMON FRAME (midpoint between the shoulders, x forward, y left, z up); tip_link is the palm
# centre, the common hand frame of the paper (z = approach direction from the wrist toward the
# fingertips, x = palm normal out of the palm, y = z cross x). Operator and avatar palms coincide
# when both hand frames have the same pose in their common frames.
#
# q_initial puts every palm at the common working pose, in its common frame:
#   left palm (0.38, +0.20, -0.35) m, right palm (0.38, -0.20, -0.35) m,
#   rotation Ry(+90 deg + 15 deg): palm facing down, approach pitched 15 deg down toward the table
#   (approach z = (cos15, 0, -sin15): forward and down; palm normal x = (-sin15, 0, -cos15): down,
#   slightly back; y = +y), as a hand reaching for a table top.
# The pitch and the avatar configurations make the avatar HAND the lowest part of each avatar arm
# (at least 3 cm below the wrist, forearm and sensor at q_initial and over the reach_press poses
# lowered by up to 10 cm), so on the table the hand touches first and the wrist F/T sensor sees
# the contact (tests/rt/test_arm_model.cpp, AvatarHandLowest.*). From the working pose the demo
# workspace (+0.20 m forward, +-0.15 m sideways, -0.15 m down and the corners of that box) is
# reachable by every arm with at least 10 deg to every joint limit (ArmConfig.*); the operator
# arms stay in their branch outside the operator's forearm. A steeper pitch (30-50 deg) leaves
# the avatar arms' wrist joint 5 and the operator arms under 10 deg at the workspace corners.
# q_null is the preferred (elbow) configuration for the null-space terms; here the working pose.
arms:
  operator_left:
    side: operator
    urdf: urdf/operator_station.urdf      # relative to this file's directory
    root_link: operator_station
    base_link: left_panda_link0
    tip_link: left_palm
    ft_link: left_ft_sensor
    hand_xyz: [0, 0, 0]                   # extra hand-frame offset after tip_link
    hand_rpy: [0, 0, 0]
    q_initial: [1.372384, -0.702932, 0.223330, -2.301129, -2.158516, 1.747331, 2.354847]
    ft_calibration:                       # sim_ode's nominal sensor bias (docs/sim_ode.md)
      bias_force_N: [1.2, -0.8, 2.5]
      bias_torque_Nm: [0.04, -0.03, 0.015]
    q_null: [1.372384, -0.702932, 0.223330, -2.301129, -2.158516, 1.747331, 2.354847]
  operator_right:
    side: operator
    urdf: urdf/operator_station.urdf
    root_link: operator_station
    base_link: right_panda_link0
    tip_link: right_palm
    ft_link: right_ft_sensor
    hand_xyz: [0, 0, 0]
    hand_rpy: [0, 0, 0]
    q_initial: [-0.918537, -0.811334, -0.470785, -2.272879, 2.002303, 2.001933, -0.906146]
    ft_calibration:                       # sim_ode's nominal sensor bias (docs/sim_ode.md)
      bias_force_N: [1.2, -0.8, 2.5]
      bias_torque_Nm: [0.04, -0.03, 0.015]
    q_null: [-0.918537, -0.811334, -0.470785, -2.272879, 2.002303, 2.001933, -0.906146]
  avatar_left:
    side: avatar
    urdf: urdf/avatar.urdf
    root_link: avatar_torso
    base_link: left_panda_link0
    tip_link: left_palm
    ft_link: left_ft_sensor
    hand_xyz: [0, 0, 0]
    hand_rpy: [0, 0, 0]
    q_initial: [1.142086, -0.511067, 0.077323, -2.700917, -2.293203, 1.828640, 2.321242]
    ft_calibration:                       # sim_ode's nominal sensor bias (docs/sim_ode.md)
      bias_force_N: [1.2, -0.8, 2.5]
      bias_torque_Nm: [0.04, -0.03, 0.015]
    q_null: [1.142086, -0.511067, 0.077323, -2.700917, -2.293203, 1.828640, 2.321242]
  avatar_right:
    side: avatar
    urdf: urdf/avatar.urdf
    root_link: avatar_torso
    base_link: right_panda_link0
    tip_link: right_palm
    ft_link: right_ft_sensor
    hand_xyz: [0, 0, 0]
    hand_rpy: [0, 0, 0]
    q_initial: [-1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355]
    ft_calibration:                       # sim_ode's nominal sensor bias (docs/sim_ode.md)
      bias_force_N: [1.2, -0.8, 2.5]
      bias_torque_Nm: [0.04, -0.03, 0.015]
    q_null: [-1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355]
