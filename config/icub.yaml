# iCub (example-robot-data's icub.urdf), the authors' published defaults where it
# gives one. These differ from theirs or are ours: the centroid weight (57), the exact Hessian (they
# used limited-memory), the CoM speed, Ipopt's acceptable and warm-start options, and the terms
# marked as additions to the report. What walks in every direction (README, "Walks"; docs/design.md,
# "Walking in every direction: the default"): the planar gate over the interval, 0.13 m between the
# feet, the horizon-end CoM terms within 1 m, the settle costs waiting for the stance, each foot's
# heading a step past the other's, (58)'s axes along the heading, a 60 s cycle budget, 400 tail
# iterations, and the mode search's shipped-plan seeds and late lift-off.
# ROS 2 params file: ros2 run dcc_planner_ros planner_node --ros-args --params-file config/icub.yaml
# The command line reads the same file: dcc-planner walk --params config/icub.yaml ...
# Units are SI; each parameter's meaning is in the comment above it.
/**:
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
      foot_offset_x: 0.03
      # frame kept at its standing orientation (eq. 62)
      orientation_frame: chest
    horizon:
      # number of control intervals N in the horizon
      knots: 20
      # duration of one interval [s]
      dt: 0.1
      # what an interval's rows and costs read at its end: 'knot', x_k+1; 'prediction', x_k + dt f(x_k, u_k) (the stage form) (knot | prediction)
      interval_end: knot
    contact:
      # normal complementarity variant (dcc | hyperbolic | classical)
      normal: dcc
      # planar complementarity variant (tanh | relaxed)
      planar: tanh
      # contact points: 'kinematic', the joints' forward kinematics (44), planar condition per foot; 'states', tied by (44) (kinematic | states)
      points: kinematic
      # how DCC (14) holds between knots: rate, difference, both_ends or invariant (complementarity.DCC_DISCRETIZATIONS) (rate | difference | both_ends | invariant)
      dcc_discretization: invariant
      # which heights a foot's planar DCC (29)-(31) reads: 'start', the interval's first knot; 'lowest', the points lowest over the interval, at its first knot; 'interval', those points at the lower of its two knots (complementarity.foot_planar_dcc) (start | lowest | interval)
      planar_gate: lowest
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
      # bound M_v on the contact-point controls (x, y, z), eq. (50) [m/s]
      max_point_velocity: [2.0, 2.0, 5.0]
    limits:
      # d_min: lateral distance of the left foot's mean point in the right foot's frame, no cross-steps (eq. 53), for parallel feet [m]
      min_feet_distance: 0.13
      # d_min of eq. (53) for feet whose headings differ by much more than feet_turn_scale; between, d_turned + (d_min - d_turned) exp(-(1 - cos dyaw) / (1 - cos feet_turn_scale)) [m]
      min_feet_distance_turned: 0.13
      # heading difference of the feet over which eq. (53)'s d_min falls from min_feet_distance towards min_feet_distance_turned (by 1/e at it) [rad]
      feet_turn_scale: 0.3
      # M_hf: bound on the feet's mean-point height difference (eq. 54) [m]
      max_feet_height_difference: 0.04
      # x_zmin: lowest CoM height (eq. 55) [m]
      min_com_height: 0.3
      # M_hw: bound on each angular-momentum component (eq. 56) [kg m^2/s]
      max_angular_momentum: 10.0
      # bound on each joint velocity u_s (the URDF's when lower) [rad/s]
      max_joint_velocity: 2.0
      # bound on each base linear velocity component v_B [m/s]
      max_base_velocity: 1.0
      # bound on each quaternion-rate component u_rho [1/s]
      max_quaternion_rate: 2.0
      # each foot's normal load at the horizon's last knot at least this share of m|g|, the normal forces' sum within it of m|g|, the CoM's velocity within 5 cm/s and the angular momentum within 0.5 kg m^2/s (an addition to the report, measured as an option; 0: no such rows)
      terminal_foot_load: 0.0
    weights:
      # Gamma_p: mean contact point towards its target (eq. 57); the authors published 100 [1/m^2]
      contact_centroid: 1000.0
      # Gamma_Gh^p: linear momentum towards m x'* (eq. 58)
      com_velocity: 1.0
      # per-axis weights W_v of eq. (58): along the direction of travel, across it, vertical
      com_velocity_axes: [10.0, 0.1, 1.0]
      # Gamma_frame: orientation frame towards its desired orientation, quaternion distance (eq. 62)
      frame_orientation: 90.0
      # the frame weight grows as exp(growth t/T) along the horizon, as in the authors' code
      frame_orientation_growth: 1.0
      # Gamma_regu_rho: u_rho towards zero (eq. 63)
      base_quaternion_rate: 50.0
      # Gamma_regf: each force near 1/n_p of its foot's total (eq. 64) [1/N^2]
      force_distribution: 0.1
      # Gamma_regs: s' + K_s (s - s*) towards zero (eq. 65)
      joint_regularization: 0.1
      # K_s of eq. (65) [1/s]
      joint_posture_gain: 1.0
      # Gamma_swing: planar point motion only at swing height (eq. 66)
      swing: 1000.0
      # the contact points' heights near the goal, so that a foot lands (an addition to the report) [1/m]
      ground_contact: 10.0
      # the CoM (x, y) over the mean contact point near the goal, to end on both feet (an addition) [1/m^2]
      support_centre: 1000.0
      # Gamma_yaw: both feet towards the goal yaw (eq. 61)
      foot_yaw: 2000.0
      # the capture point over the centre of pressure at the last knot (an addition to the report) [1/m^2]
      terminal_capture: 100000.0
      # the CoM (x, y) at the last knot at the horizon's travel, x_0 + |x'*| T towards the goal and capped there (an addition to the report) [1/m^2]
      terminal_com: 60000.0
      # the CoM (x, y) at the last knot over the mean contact point (an addition to the report) [1/m^2]
      terminal_support: 60000.0
      # Gamma_regu_p: contact-point controls towards zero (eq. 67)
      point_velocity: 1.0
      # Gamma_regu_f: force-rate controls towards zero (eq. 68)
      force_rate: 0.0001
    targets:
      # h*: desired swing height of the contact points (eq. 66) [m]
      swing_height: 0.02
      # |x'*|: desired CoM speed towards the target (eq. 58); the authors asked 0.05-0.07 [m/s]
      com_speed: 0.15
      # distance to the goal within which ground_contact and support_centre fade in [m]
      settle_distance: 0.3
      # yaw error to the goal within which they fade in too (a turn in place steps) [rad]
      settle_yaw: 0.5
      # distance of the farther foot from its place in the standing stance at the goal within which the settle costs fade in too (0: not used; the last step in) [m]
      settle_stance: 0.1
      # distance to the goal within which terminal_com and terminal_support fade in, within settle_yaw of its yaw too (0: at every distance) [m]
      finish_distance: 1.0
      # how far ahead of the mean contact point its target is put each cycle (the authors' 0.1 m) [m]
      target_step: 0.1
      # how far towards the goal yaw the feet's and frame's yaw targets (eqs. 61, 62) move each cycle [rad]
      yaw_step: 0.2
      # what each foot's yaw target (eq. 61) is yaw_step ahead of: the feet's mean heading (mean) or the other foot's heading (other); the frame's (62) is always the mean's (mean | other)
      foot_yaw_from: other
      # within this distance of the goal the desired CoM speed falls linearly to zero [m]
      slow_down_distance: 0.2
      # the CoM's mean velocity over the walk at |x'*| (eq. 58 over the walk): the horizon-end CoM target (weights.terminal_com) is put ahead by the distance the CoM has fallen behind |x'*| t since the walk's start, at most this (0: not used) [m]
      pace_lead: 0.0
      # the capture point at the last knot (weights.terminal_capture) this share of x'*/omega ahead of the centre of pressure: the plan ends walking on at (58)'s velocity (1), or at rest (0)
      capture_lead: 0.0
      # W_v's axes (eq. 58): along and across the direction to the goal (travel) or the feet's yaw target (heading) (travel | heading)
      com_velocity_axes: heading
    solver:
      # Ipopt tol
      tolerance: 0.001
      # Ipopt constr_viol_tol
      constraint_tolerance: 0.0001
      # Ipopt max_iter per solve (a cold start from standing takes 850-2300)
      max_iterations: 1000
      # Ipopt max_cpu_time per solve [s]
      max_cpu_time: 300.0
      # CPU-time budget of a warm cycle's solve, retry and recovery together [s]
      warm_max_cpu_time: 60.0
      # Hessian of the Lagrangian (structured_nlp.py) (gauss-newton | exact | limited-memory)
      hessian: exact
      # structured (one interval's derivatives compiled to C) or casadi (the whole horizon, virtual machine) (structured | casadi)
      derivatives: structured
      # Ipopt's sparse linear solver (mumps)
      linear_solver: mumps
      # Ipopt acceptable_tol: optimality accepted early (the authors used 1; feasibility is never relaxed)
      acceptable_tolerance: 0.01
      # Ipopt acceptable_iter (the authors used 2)
      acceptable_iterations: 5
      # Ipopt print_level
      print_level: 0
      # more Ipopt options, 'name=value' separated by ';'
      extra_ipopt_options: ''
      # warm-start each cycle from the previous solution, shifted
      warm_start: true
      # Ipopt warm_start_bound_push and mult/slack pushes (the authors' 1e-2 took 2-3x the iterations here)
      warm_start_push: 1.0e-06
      # Ipopt mu_init of warm-started solves
      warm_start_mu: 0.0001
      # the warm start's new tail knots: hold (last knot repeated) or feasible (re-solved from the old last knot) (hold | feasible)
      shift: feasible
      # intervals of each tail solve of the feasible shift
      tail_knots: 2
      # Ipopt max_iter of the feasible shift's tail solve
      tail_max_iterations: 400
      # the cold start's first guess: standing (its plan, then where it takes no step the lift-off continuation of a foot from it), or one foot's forces moved to the other; no footstep in either (standing | unload-left | unload-right)
      first_guess: standing
      # converged first plans to warm-start from: 'shipped' (config/plans), a folder, or '' for none
      plan_library: shipped
      # the cold start's continuation: relaxations scaled by each factor in turn; the last must be 1
      cold_start_relaxations: [3.0, 1.0]
      # the cold start's last continuation, after the others and the mirrored guess failed
      cold_start_last_relaxations: [30.0, 10.0, 3.0, 1.0]
      # Ipopt mu_init of the cold start's continuation (it starts with the warm start's pushes, from a guess)
      cold_start_mu: 0.01
      # the normal variant whose cold plan starts the cold start of another configured variant (dcc | hyperbolic | classical)
      cold_start_normal: dcc
      # a warm cycle: converged (Ipopt), checked (Ipopt stopped at the first feasible iterate that passes the plan checks) or rti (solver.rti_steps SQP steps, then Ipopt if infeasible) (converged | checked | rti)
      mode: converged
      # SQP steps of a warm cycle in solver.mode rti (full steps)
      rti_steps: 5
      # the QP of rti: piqp (whole Hessian regularised) or hpipm (Riccati on the stage form, core/solvers/stage_rti.py) (piqp | hpipm)
      rti_qp: piqp
      # after a failed warm solve: none, or the cold start's continuation from the shifted plan after the retry without multipliers, and within settle_distance of the goal from the standing guess (none | cold-continuation)
      recovery: cold-continuation
    mode_search:
      # when the walk stalls, also solve the cycle from a seed (the sliding-gate continuation, or the library seed) and keep the cheaper plan that passes the checks
      enabled: true
      # cycles without progress towards the goal after which the search runs (and again after as many more), before the walk's first step
      stall_cycles: 5
      # the stall once a foot has been off the ground at a cycle's start (stall_cycles: before the walk's first step)
      stepping_stall_cycles: 3
      # cycles after a search that kept no plan before the next seed is tried (a kept plan waits stall_cycles)
      retry_cycles: 1
      # a seed's plan is kept only if it changes the contact mode: it lifts a foot at an earlier knot than the cycle's plan, or one that plan keeps down
      new_mode: true
      # a fall of the distance to the goal that counts as progress [m]
      progress: 0.01
      # a fall of the yaw error that counts as progress [rad]
      progress_yaw: 0.02
      # the first search of a stall solves the cycle from the shipped first plan of the nearest direction, moved under the robot, the second from its mirror image; the next ones through the sliding gate of each foot in turn
      library_seed: true
      # a stall's first search where the cycle's plan keeps both feet down and unloads neither under a tenth of the weight: the lift-off continuation of the foot less loaded at the horizon's end, from this many knots before it (0: not tried)
      late_lift_off: 4
      # the sliding gate of the seeded foot on the ground in the continuation (complementarity.foot_planar_dcc)
      slide: 0.3
      # the continuation's steps: the seeded foot's load, as a share of the weight m|g|, over which its gate falls by e, in each solve before the configured problem
      slide_loads: [0.5, 0.2, 0.1]
    walk:
      # knots the horizon advances per cycle
      advance_knots: 2
      # mean contact point within this distance of the goal [m]
      goal_tolerance: 0.05
      # feet yaw within this of the goal yaw [rad]
      yaw_tolerance: 0.1
      # cycles before giving up
      max_cycles: 200
      # cycles within tolerance, at rest, that count as reached
      settle_cycles: 3
      # a plan check: a loaded contact point's planar speed [m/s]
      max_loaded_slip_speed: 0.01
      # a plan check: h n^T f of a contact point (eq. 8), 2 N at 1 cm [N m]
      max_contact_product: 0.02
      # a plan check: the CoM state off the joints' CoM (numeric Pinocchio) [m]
      max_com_error: 0.0001
      # a plan check: |f_t| - mu f_n of a contact force (eq. 49) [N]
      max_friction_violation: 0.001
      # samples per interval of the plan check between knots
      check_substeps: 8
    node:
      # frame of odometry poses, goals and every planned position
      world_frame: world
      # child frame of the odometry: the floating base
      base_frame: root_link
      # joint states or odometry older than this, against the node's clock, are stale and not planned from (0: no check) [s]
      max_state_age: 0.5
      # an estimated contact point this close to the ground, carrying force in the previous plan, is put on the ground [m]
      contact_height: 0.002
      # failed solves in a row after which the node publishes the safe standing reference and walk gives up (planning_core)
      max_consecutive_failures: 3
      # MCAP log of every input and output: a path, 'auto' (under $ROS_LOG_DIR or ~/.ros/log), or '' for none
      log: auto
      # period of dcc_planner/status while waiting [s]
      status_period: 1.0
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
