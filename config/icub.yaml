# iCub (example-robot-data's icub.urdf), the authors' published defaults (formulation.md).
# ROS 2 params file: ros2 run dcc_planner_ros planner_node --ros-args --params-file config/icub.yaml
# The command line reads the same file: dcc-planner walk --params config/icub.yaml ...
# Units are SI; each parameter's meaning is in the comment above it.
dcc_planner:
  ros__parameters:
    robot:
      # robot name, used in logs and summaries
      name: icub
      # URDF path relative to example-robot-data's robots/ folder
      urdf: icub_description/robots/icub.urdf
      # joints the planner moves (s); the others are locked at zero
      joints: [torso_pitch, torso_roll, torso_yaw, l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow, r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow, l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll, r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll]
      # standing posture s* of the planned joints, in their order [rad]
      posture: [0.0, 0.0, 0.0, -0.16, 0.4, 0.0, 0.5, -0.16, 0.4, 0.0, 0.5, 0.3, 0.0, 0.0, -0.55, -0.25, 0.0, 0.3, 0.0, 0.0, -0.55, -0.25, 0.0]
      # frame of the left sole, z normal to the sole
      left_foot_frame: l_sole
      # frame of the right sole, z normal to the sole
      right_foot_frame: r_sole
      # length (x) of each foot's contact rectangle [m]
      foot_length: 0.19
      # width (y) of each foot's contact rectangle [m]
      foot_width: 0.09
      # x of the rectangle's centre in the sole frame [m]
      foot_offset_x: 0.02
      # frame kept at its standing orientation (eq. 62)
      orientation_frame: chest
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
