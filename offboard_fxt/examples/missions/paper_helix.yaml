# The paper's scenario (control-law.md section 13) on the default x500-class airframe:
# take off, fly the cylindrical spiral x = cos(0.5 t), y = sin(0.5 t), z = 1 + 0.2 t with yaw
# 0.3 rad, then land. Positions are local ENU metres about the arming position (z = height).
name: paper_helix
description: Take off to 1 m, fly the paper's spiral (r = 1 m, 0.5 rad/s, climbing 0.2 m/s), land.

vehicle:
  airframe: x500          # the bundled airframe (sitl_plant/airframes/x500.yaml): mass, g, hover thrust, motor lag
  attitude_tau_s: 0.16    # PX4's attitude + rate loop on it: 63 % of a 5 deg tilt step
  velocity_noise_m_s: 0.02  # a PX4-class velocity estimate (SIH: 0.021 m/s)
  max_tilt_deg: 35.0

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

frame:
  convention: enu
  yaw: fixed
  yaw_rad: 0.3            # psi_d of the paper

safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 4.0, min_z_m: -0.5, max_z_m: 8.0}
  max_tilt_deg: 35.0
  max_speed_m_s: 2.0
  max_position_error_m: 1.5
  telemetry_timeout_s: 0.5
  fault_action: land

segments:
  - {type: takeoff, height_m: 1.0, speed_m_s: 0.5}
  - {type: hold, duration_s: 2.0}
  # The spiral starts at angle 0, i.e. (1, 0, 1); a minimum-jerk line takes the vehicle there.
  # 24 s = 2 s phase ramp in + 20 s at 0.5 rad/s + 2 s ramp out.
  - type: helix
    centre_m: [0.0, 0.0, 1.0]
    radius_m: 1.0
    angular_rate_rad_s: 0.5
    climb_rate_m_s: 0.2
    start_angle_rad: 0.0
    duration_s: 24.0
    ramp_s: 2.0
    entry_speed_m_s: 0.5
  - {type: hold, duration_s: 1.0}
  - {type: land, speed_m_s: 0.5}
