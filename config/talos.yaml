# TALOS (example-robot-data's talos_reduced.urdf): 22 planned joints (legs 12, torso 2, arms 4 + 4)
# at the half-sitting posture. Contact model and weights as for iCub, forces scaled by the mass
# where the issue that uses them says so. Units are SI.
dcc_planner:
  ros__parameters:
    robot:
      # robot name, used in logs and summaries
      name: talos
      # URDF path relative to example-robot-data's robots/ folder
      urdf: talos_data/robots/talos_reduced.urdf
      # joints the planner moves (s); the others are locked at zero
      joints: [torso_1_joint, torso_2_joint, arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint, arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint, leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint, leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint]
      # standing posture s* of the planned joints, in their order [rad]
      posture: [0.0, 0.006761, 0.25847, 0.173046, -0.0002, -0.525366, -0.25847, -0.173046, 0.0002, -0.525366, 0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708, 0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708]
      # frame of the left sole, z normal to the sole
      left_foot_frame: left_sole_link
      # frame of the right sole, z normal to the sole
      right_foot_frame: right_sole_link
      # length (x) of each foot's contact rectangle [m]
      foot_length: 0.2
      # width (y) of each foot's contact rectangle [m]
      foot_width: 0.1
      # x of the rectangle's centre in the sole frame [m]
      foot_offset_x: 0.0
      # frame kept at its standing orientation (eq. 62)
      orientation_frame: torso_2_link
    horizon:
      # number of control intervals N in the horizon
      knots: 20
      # duration of one interval [s]
      dt: 0.1
    contact:
      # normal complementarity variant (dcc | hyperbolic | classical)
      normal: dcc
      # planar complementarity variant (tanh | relaxed)
      planar: tanh
      # static friction coefficient mu (eq. 49)
      friction_coefficient: 0.3
      # DCC Baumgarte gain K_bs (eq. 14) [1/s]
      dcc_gain: 20.0
      # DCC relaxation eps (eq. 14) [N m/s]
      dcc_epsilon: 0.05
      # sech scaling k_h (eq. 20) [1/m]
      hyperbolic_scaling: 500.0
      # force decay gain K_fz (eq. 22) [1/s]
      hyperbolic_gain: 250.0
      # relaxation eps of h n^T f <= eps (eq. 9) [N m]
      classical_epsilon: 0.004
      # tanh scaling k_t of the planar DCC (eq. 31) [1/m]
      planar_scaling: 10.0
      # relaxation eps_p of the relaxed planar condition (eq. 102) [N m/s]
      planar_epsilon: 0.005
      # bound M_f on each force-rate component (eq. 51) [N/s]
      max_force_rate: 100.0
      # bound M_v on each contact-point control (eq. 50) [m/s]
      max_point_velocity: 1.0
    toy:
      # mass m [kg]
      mass: 0.2
      # initial height x0 [m]
      initial_height: 0.1
      # initial velocity v0 [m/s]
      initial_velocity: 0.0
      # horizon length [s]
      duration: 1.0
      # number of intervals
      knots: 100
      # bound M_uf on the contact-force rate (eq. 86) [N/s]
      max_force_rate: 100.0
      # regularisation weight on u_f^2 beside min p^2 [1/s]
      force_rate_weight: 0.01
