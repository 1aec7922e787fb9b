# ArduCopter-SITL-like quadrotor: the built-in "quad" that ArduCopter's SITL flies (ArduPilot
# master of 2025-07, 4.7.0-dev), with ArduCopter's attitude loop defaults mapped onto this plant's
# PX4-structured loop, its arming delay and spool-up, and its thrust as measured in GUIDED_NOGPS.
# Fly it with `sitl-plant --autopilot ardupilot --airframe arducopter_quad`. Body FRD.
# Sources, cited per line:
#   [FRAME]  ArduPilot libraries/SITL/SIM_Frame.h (Model defaults) and SIM_Frame.cpp (inertia)
#   [ATC]    ArduPilot libraries/AC_AttitudeControl (AC_AttitudeControl.h, _Multi.h defaults)
#   [INS]    ArduPilot AP_InertialSensor INS_GYRO_FILTER default
#   [8.2]    shared/design/mavlink.md section 8.2 (measured on ArduCopter SITL)
#   [log]    docs/real-sitl/arducopter-4.7dev_paper_helix_fxt.csv
name: arducopter_quad
mass_kg: 3.0                      # Model.mass [FRAME]
g_m_s2: 9.81
# SIM_Frame.cpp when no inertia is given: Ixx = Iyy = m 0.25 (d/2)^2, Izz = m 0.5 (d/2)^2 with
# diagonal_size d = 0.35 m [FRAME]
inertia_kg_m2: [0.02297, 0.02297, 0.04594]
# GUIDED_NOGPS with GUID_OPTIONS 8 (thrust = collective): hover 0.361 in four runs (0.362 in
# GUIDED) [8.2]; the observer on the real flight implied 0.3607 [log]. ArduCopter linearises its
# thrust curve (MOT_THST_EXPO 0.65 against the SITL propeller's propExpo 0.65 [FRAME]), so the
# collective is taken as linear in thrust.
hover_thrust: 0.361
thrust_model_factor: 0.0
# ArduPilot's SITL motor has no first-order lag, only a slew limit (Model.slew_max 150 [FRAME]);
# a 10 ms lag stands in for it here (assumed, not measured).
motor_tau_up_s: 0.010
motor_tau_down_s: 0.010
yaw_moment_m: 0.016               # assumed (x500 value); yaw is not exercised by the missions
# Model.refSpd 15.08 m/s at refAngle 45 deg gives quadratic drag m g tan 45 / 15.08^2 = 0.13
# N/(m/s)^2 [FRAME]; linearised at the missions' 0.5-1 m/s, plus momentum drag (mdrag_coef 0.2)
drag_lin_n_s_m: [0.2, 0.2, 0.2]
drag_ang_n_m_s: [0.002, 0.002, 0.002]   # assumed small (SITL has no explicit angular damper)
rotors:                           # quad X, motors on a 0.35 m diagonal: 0.175 m at 45 deg [FRAME]
  - {x_m: 0.1237, y_m: 0.1237, spin: ccw}    # front right
  - {x_m: -0.1237, y_m: -0.1237, spin: ccw}  # rear left
  - {x_m: 0.1237, y_m: -0.1237, spin: cw}    # front left
  - {x_m: -0.1237, y_m: 0.1237, spin: cw}    # rear right

# No gyro noise in ArduPilot's default SITL; the rate loop sees the gyro through
# INS_GYRO_FILTER 20 Hz [INS].
imu_noise:
  gyro_cutoff_hz: 20.0

# ArduCopter's arming: a 2 s delay with the motor interlock off, then MOT_SPOOL_TIME 0.5 s; the
# throttle stays at zero until the spool-up ends whatever is commanded (read from ArduCopter's
# source and its log: armed 43.05 s, interlock 45.05 s, "not landed" 45.55 s) [8.2]. The
# real take-off [log]: ARM sent at 43.04 s, the vehicle leaves the ground at 45.6 s.
arming:
  delay_s: 2.0
  spool_up_s: 0.5

# ArduCopter's EKF3 output: 26-46 mm RMS from the simulator's truth in calm hover [8.2]; its
# LOCAL_POSITION_NED is very smooth (velocity residual after a 1 s fit 0.0001-0.001 m/s, position
# 0.0001 m [log]). The delay was not measured (the clean flight has no cycle to read a phase
# from): none is modelled. On the ground, armed, EKF3 stays put: over the 2.5 s from arming to
# lift-off the real log's height moved 0.05 mm and its climb rate read at most 0.0005 m/s [log],
# so no ground drift is modelled.
estimate:
  rate_hz: 400.0                  # ArduCopter's main loop rate (SCHED_LOOP_RATE 400)
  vel_noise_std_m_s: [0.0005, 0.0005, 0.0005]
  pos_noise_std_m: [0.0001, 0.0001, 0.0001]
  pos_wander_std_m: [0.035, 0.035, 0.035]
  pos_wander_tau_s: 20.0
  vel_bias_std_m_s: [0.005, 0.005, 0.005]
  vel_bias_tau_s: 5.0

# ArduCopter's attitude loop defaults on this plant's PX4-structured loop [ATC]: angle P 4.5 on
# all axes (AC_ATTITUDE_CONTROL_ANGLE_P); rate PID roll/pitch P 0.135, I 0.135, D 0.0036, IMAX
# 0.5; yaw P 0.18, I 0.018, D 0, IMAX 0.5. Not modelled: ArduCopter's input shaping
# (ATC_INPUT_TC 0.15 s), its square-root angle controller with ATC_ACCEL_*_MAX, the rate
# feed-forward and the 20 Hz target/error filters: the plant's loop is PX4's structure.
autopilot_params:
  MC_ROLL_P: 4.5
  MC_PITCH_P: 4.5
  MC_YAW_P: 4.5
  MC_ROLLRATE_P: 0.135
  MC_ROLLRATE_I: 0.135
  MC_ROLLRATE_D: 0.0036
  MC_RR_INT_LIM: 0.5
  MC_PITCHRATE_P: 0.135
  MC_PITCHRATE_I: 0.135
  MC_PITCHRATE_D: 0.0036
  MC_PR_INT_LIM: 0.5
  MC_YAWRATE_P: 0.18
  MC_YAWRATE_I: 0.018
  MC_YAWRATE_D: 0.0
  MC_YR_INT_LIM: 0.5
  MOT_THST_HOVER: 0.39            # as read on the real vehicle (it does not learn in GUIDED_NOGPS) [8.2]

# ArduPilot's SITL quad has no landing gear: on the ground it is held level (SIM_Aircraft
# GROUND_BEHAVIOR_NO_MOVEMENT zeroes roll and pitch), which hides a tip-over. The plant gives it
# the Gazebo x500's gear (feet at x +-0.125, y +-0.132 m, 0.227 m below the centre of mass,
# rotors at +-0.174 m; PX4-gazebo-models x500_base/model.sdf) scaled to its 0.1237 m arm
# (assumed): tip angle atan(0.0889 / 0.1614) = 28.8 deg. Friction assumed (hard plastic feet on
# concrete): static 0.6, kinetic 0.45. Leg deflection under the weight assumed 2 mm.
landing_gear:
  foot_x_m: 0.0889
  foot_y_m: 0.0938
  foot_z_m: 0.1614
  friction_static: 0.6
  friction_kinetic: 0.45
  deflection_m: 0.002
