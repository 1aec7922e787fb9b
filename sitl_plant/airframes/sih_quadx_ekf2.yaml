# PX4 SIH quadx with EKF2's measured estimate error: sih_quadx.yaml (PX4 v1.16's simulator-in-
# hardware quadx, airframe 10040 "sihsim_quadx") with every field the same except the estimate
# section, whose terms are fitted to EKF2's error against SIH's truth in the real logs (the
# accelerometer's noise integrated into the velocity and position, a faster wander; fit numbers
# below). Keep the other fields in step with sih_quadx.yaml (tests/plant/test_airframes.py
# checks that they are equal). sih_quadx.yaml keeps the white-noise estimate (the same 1 s fit
# figures, less of the 0.5-1.5 Hz content that makes a loop chase its estimate).
# Body FRD: x forward, y right, z down. Sources, cited per line:
#   [SIH]    PX4 v1.16 src/modules/simulation/simulator_sih (sih_params.c defaults, sih.cpp model)
#   [10040]  PX4 v1.16 ROMFS/px4fmu_common/init.d-posix/airframes/10040_sihsim_quadx
#   [MC]     PX4 v1.16 rc.mc_defaults and the mc_att_control / mc_rate_control parameter defaults
#   [8.x]    shared/design/mavlink.md section 8 (measured on PX4 v1.16 SIH)
#   [log]    docs/real-sitl/px4-v1.16-sih_paper_helix_fxt.csv (the shipped helix flown on it)
#   [tko]    docs/real-sitl/px4-v1.16-sih_takeoff_*.csv (four take-offs with SIH's truth)
#   [gz]     PX4-gazebo-models x500_base/model.sdf (the Gazebo x500's landing gear)
name: sih_quadx_ekf2
mass_kg: 1.0                      # SIH_MASS [SIH]
g_m_s2: 9.81                      # SIH uses WGS84 gravity at the home latitude, 9.81 at 47.4 deg [SIH]
inertia_kg_m2: [0.025, 0.025, 0.030]  # SIH_IXX, SIH_IYY, SIH_IZZ (products SIH_IXY.. 0) [SIH]
rotor_max_thrust_n: 5.0           # SIH_T_MAX per rotor, thrust = T_MAX * u, u in [0, 1] [SIH]
hover_thrust: 0.4905              # m g / (4 T_MAX) = 9.81 / 20; PX4 measured 0.486-0.491 [8.1]
thrust_model_factor: 0.0          # thrust linear in u (sih.cpp _T_B), THR_MDL_FAC 0 as booted [SIH][8.1]
motor_tau_up_s: 0.05              # SIH_T_TAU: u += dt / T_TAU (u_sp - u), the same both ways [SIH]
motor_tau_down_s: 0.05            # SIH_T_TAU [SIH]
yaw_moment_m: 0.02                # SIH_Q_MAX / SIH_T_MAX = 0.1 N m / 5 N (yaw moment Q_MAX * u) [SIH]
drag_lin_n_s_m: [1.0, 1.0, 1.0]   # SIH_KDV: F = -KDV v on the world (air-relative) velocity [SIH]
drag_ang_n_m_s: [0.025, 0.025, 0.025]  # SIH_KDW: M = -KDW w [SIH]
rotors:                           # SIH_L_ROLL = SIH_L_PITCH = 0.2 m at the normalised (+-1, +-1)
  - {x_m: 0.2, y_m: 0.2, spin: ccw}    # 1 front right (CA_ROTOR0 (1, 1)) [SIH][10040]
  - {x_m: -0.2, y_m: -0.2, spin: ccw}  # 2 rear left (CA_ROTOR1 (-1, -1)) [SIH][10040]
  - {x_m: 0.2, y_m: -0.2, spin: cw}    # 3 front left (CA_ROTOR2 (1, -1), KM -0.05) [SIH][10040]
  - {x_m: -0.2, y_m: 0.2, spin: cw}    # 4 rear right (CA_ROTOR3 (-1, 1), KM -0.05) [SIH][10040]

# IMU noise (sih.cpp reconstruct_sensors_signals, from Bulka and Nahon, ICRA 2018): white per IMU
# sample, the larger values while the rotors give thrust, the smaller ones otherwise [SIH]. (Later
# PX4 versions switch the larger set off; v1.16 is the version measured here.) The rate loop sees
# the gyro through PX4's IMU_GYRO_CUTOFF 40 Hz low-pass [MC]; the D term adds IMU_DGYRO_CUTOFF
# 30 Hz (built into the plant's rate loop).
imu_noise:
  gyro_std_rad_s: [0.14, 0.07, 0.03]       # armed [SIH]
  accel_std_m_s2: [0.5, 1.7, 1.4]          # armed [SIH]
  gyro_std_idle_rad_s: [0.01, 0.01, 0.01]  # motors stopped [SIH]
  accel_std_idle_m_s2: [0.1, 0.1, 0.1]     # motors stopped [SIH]
  sample_hz: 250.0        # SIH's loop rate: the logged timestamps sit on a 4 ms grid [log]
  gyro_cutoff_hz: 40.0    # IMU_GYRO_CUTOFF [MC]

# What PX4 reports (EKF2 fusing SIH's simulated GPS, baro and magnetometer), not the truth.
estimate:
  # Estimator + telemetry delay. The phase of vertical acceleration behind the thrust command at
  # the limit cycle put PX4's loop some 20 ms beyond a delay-free plant (79-81 deg against 71).
  # Fitted here: the shipped helix flown in process on this file with 10/13/16/18 ms gave
  # 3.52/3.34/3.34/3.16 Hz, thrust std 0.28/0.30/0.31/0.32, 30/35/40/43 % saturated ticks;
  # PX4 SIH [log]: 3.28 Hz, 0.31, 38 %. 14 ms plus half of the 4 ms refresh below: 16 ms.
  delay_s: 0.014
  rate_hz: 250.0                            # vehicle_local_position per IMU sample [SIH][log]
  # Fitted to EKF2's error against SIH's truth in the real take-offs (px4-v1.16-sih_takeoff_*,
  # 50 Hz, 5 s of flight each), to the estimate's residual against SIH's own dynamics (thrust
  # and attitude, KDV drag) in the held-out flight (px4-v1.16-sih_heldout_auto_fxt, 45 s at
  # 30 Hz), and to that flight's hold activity flown in process on this file [logs]:
  # * velocity: the accelerometer's noise integrated (EKF2 propagates with the IMU), amplitude
  #   spectrum sqrt(2 std^2 / 250 Hz) / (2 pi f) per body axis with std = SIH's armed
  #   accelerometer noise (0.5, 1.7, 1.4) m/s^2: measured 6.3, 2.2, 5.1 mm/s/rtHz at 4 Hz
  #   against 6.1, 1.8, 5.0 (ENU x/y/z = body y/x/z, nose north); it follows that random walk
  #   down to 0.15-0.2 Hz, the GNSS correction sits below (0.1 Hz). This is what puts the loop's
  #   roll (east-west, body y) above its pitch on PX4 SIH.
  # * position: that error integrated, plus a smooth part the velocity does not see (the wander,
  #   amplitude 0.157 / (2 pi f)^2 m/rtHz above 0.2 Hz: y, the axis with the least accelerometer
  #   noise, measured 11.8 / 5.0 / 2.6 / 1.4 mm/rtHz at 0.6 / 0.9 / 1.3 / 2 Hz, modelled 11.5 /
  #   5.1 / 2.4 / 1.0 with both terms). Its rate is the velocity's disagreement with the
  #   position's rate: measured 25 mm/s/rtHz / f at 0.2-3 Hz in every axis, 120-170 mm/s/rtHz at
  #   0.1-0.2 Hz (modelled 25 / f, 98-134). A velocity bias of 0.1 m/s (tau 5 s) instead of the
  #   faster wander also gives the slow disagreement but puts 1/f noise into the velocity that
  #   the real one does not have (hold pitch 3.4-4.1 deg against 2.8, velocity 1 s residual
  #   38-42 mm/s in y against 26).
  # * white: 2 mm/s and 0.4 mm (the spectra's floors at 7-12 Hz).
  # The held-out mission in process, seeds 1-3 (PX4 SIH): hold roll / pitch command std 3.2-4.4
  # / 2.5-3.6 deg (5.0 / 2.8), roll 0.7-1.5 Hz 4.2-4.8 deg (3.7), peak 0.94-1.05 Hz (0.94-1.05),
  # 1 s velocity residual x/y/z 55-60 / 28-31 / 31-33 mm/s (58 / 26 / 30), RMSE 36-46 mm (41).
  vel_noise_std_m_s: [0.002, 0.002, 0.002]
  pos_noise_std_m: [0.0004, 0.0004, 0.0004]
  inertial_noise_std_m_s2: [0.5, 1.7, 1.4]   # body FRD, per 4 ms refresh: SIH's accelerometer [SIH]
  inertial_fusion_hz: 0.1
  # EKF2's position drifts from SIH's truth by 0.2-0.8 m over a minute, also in a smooth flight [8.3]
  pos_wander_std_m: [0.25, 0.25, 0.25]
  pos_wander_tau_s: 10.0
  pos_wander_smooth_s: 1.0
  # and at times its velocity disagrees with the position's rate for longer (the log's end:
  # -0.1 m/s reported on the ground while the position stands still) [log]
  vel_bias_std_m_s: [0.03, 0.03, 0.03]
  vel_bias_tau_s: 5.0
  att_noise_std_rad: [0.002, 0.002, 0.004]  # EKF2 attitude: small against the gyro noise (assumed)
  # On the ground after arming, EKF2's estimate moves while the vehicle stands: height up to
  # 0.16 m, climb rate up to 0.18 m/s read before the vehicle moves [8.4][tko]. Fitted by
  # scripts/fit_ground_drift.py (maximum likelihood over the four ground phases, 1.3-2.9 s): a
  # velocity error started at zero at arming, time constant fixed at 4 s (phases this short
  # identify only the rate 2 sigma^2 / tau), sigma z 0.090 m/s, north 0.053, east 0.139 (the
  # tilted take-offs leaned east-west; both taken as their RMS, 0.105); the height follows its
  # integral, pulled back with 2.7 s (least squares, z). After lift-off EKF2 took the height's
  # error out within about a second (0.16 -> 0 m in 1.2 s, 0.10 -> 0 m in 0.6 s) but kept the
  # horizontal one for seconds [tko]: release fitted over the 3 s after the true lift-off
  # (least squares, pooled): horizontal 4.8 s, vertical 0.64 s.
  # The ground drift stands for EKF2 on the ground: standing armed there, the wander, the
  # velocity bias and the inertial error above hold their values (they run again off the ground;
  # the wander and bias also while disarmed: EKF2 moved 2-13 cm in the second before arming). The estimate's move
  # against the truth from arming to the true lift-off, the helix's take-off in process (seeds
  # 1-5, calm air and case 1): horizontal 0.02-0.19 m, vertical 0.01-0.07 m (largest on the
  # ground 0.03-0.19 / 0.02-0.12); the real take-offs [tko]: 0.09-0.17 / 0.01-0.10 (0.10-0.18 /
  # 0.04-0.16). With the wander and bias running on the ground: up to 0.27 m horizontally, and
  # the take-off's peak error 0.49 m (the loop engaged beyond the lift-off gate's 0.3 m cap).
  ground_vel_drift_std_m_s: [0.105, 0.105, 0.090]
  ground_vel_drift_tau_s: 4.0
  ground_pos_tau_s: 2.7
  ground_drift_release_tau_s: [4.8, 4.8, 0.64]
  # Tilted on SIH's ground (below: the position held, the attitude free), EKF2's horizontal
  # velocity reads against the lean: fitted by scripts/fit_ground_drift.py (least squares of the
  # velocity change since idle along the direction the vehicle then lurched, against the sine
  # of the commanded tilt): 0.30-0.34 m/s per unit sine on the three take-offs that tilted
  # 29-35 deg, pooled with PX4's own (6 deg) 0.33 [tko]; the time constant assumed (the
  # velocity follows the tilt within a 50 Hz log sample or two).
  ground_tilt_vel_m_s: 0.33
  ground_tilt_vel_tau_s: 0.1

# PX4's attitude and rate loops: the plant's parameter table already holds the v1.16 MC_*
# defaults that rc.mc_defaults leaves in place (MC_ROLL_P 6.5 as booted [8.1], MC_ROLLRATE_P 0.15,
# I 0.2, D 0.003, K 1 ...) [MC]; MPC_THR_HOVER is set from hover_thrust above.

# SIH v1.16 has no landing gear: its ground holds the position and lets the attitude follow the
# torques (sih.cpp: the ground force cancels the sum of forces, the body rate is integrated on
# the ground as in the air) [SIH], which is how the real log could stand at 35 deg of tilt on
# the ground [8.4]. This file flies SIH's own ground (model: sih; nothing tips over), where
# sih_quadx stands on legs (the feet below, unused here, are sih_quadx's).
landing_gear:
  model: sih
  foot_x_m: 0.1437
  foot_y_m: 0.1517
  foot_z_m: 0.2609
  friction_static: 0.6
  friction_kinetic: 0.45
  deflection_m: 0.002
