# Waypoints passed through on one minimum-jerk quintic spline (no stop at the intermediate points),
# with a hold and a climb. Positions: local ENU metres about the arming position.
name: waypoints
description: Take off, pass through five waypoints on a smooth spline, hold, return, land.

vehicle: {mass_kg: 2.0, hover_thrust: 0.6, max_tilt_deg: 35.0, thrust_lag_s: 0.019,
          attitude_tau_s: 0.16, velocity_noise_m_s: 0.02}
# Gains from the vehicle (offboard_fxt.control.tuning.flight_gains(thrust_lag_s=0.019,
# attitude_tau_s=0.16, velocity_noise_m_s=0.02)): the outer loop's double pole at 0.55 / tau_eff =
# 3.1 1/s, below the attitude loop + motors it commands through (the rule in control/tuning.py;
# `mission check` prints it). The observer's width eps_o sits above a PX4-class velocity noise
# (0.02 m/s), its adaptation has a dead zone, a bound and conditional integration; the loop models
# the motors' lag, predicts the state over the loop delay and starts the take-off at lift-off.
# The paper's gains (local gain 7.7 1/s) and observer (eps_o 0.005 m/s) are for its ideal attitude
# loop: on a PX4 SIH-like vehicle they limit-cycle (thrust bang-bang at ~3 Hz).
# Fixed-time bound (Theorem 6, ideal): 7.17 s.
controller:
  name: fxt
  gains: {c1: 0.823, c2: 0.823, b: 0.5, delta: 0.3, k1: 1.538, k2: 1.538, br: 0.5, k3: 0.3, eps: 0.195}
observer: {tp_s: 2.0, p: 0.5, eps_o: 0.05, gamma: 50.0, mu: 0.05, k0: 0.0, sigma_dead_m_s: 0.04,
           k_max: 2.943, dhat_max_m_s2: 3.924, freeze_when_saturated: true}
loop: {thrust_lag: true, predict: true, takeoff_gate: true}
frame: {convention: enu, yaw: follow}
safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 6.0, min_z_m: -0.5, max_z_m: 5.0}
  max_speed_m_s: 2.0

segments:
  - {type: takeoff, height_m: 1.5, speed_m_s: 0.5, yaw: keep}
  - type: waypoints
    points_m:
      - [2.0, 0.0, 1.5]
      - [3.0, 2.0, 2.0]
      - [1.0, 3.5, 2.5]
      - [-1.5, 2.0, 2.0]
      - [-1.0, -1.0, 1.5]
    speed_m_s: 1.2                   # peak speed along the spline
  - {type: hold, duration_s: 2.0}
  - {type: goto, point_m: [0.0, 0.0, 1.5], speed_m_s: 0.8}
  - {type: land, speed_m_s: 0.4, yaw: keep}
