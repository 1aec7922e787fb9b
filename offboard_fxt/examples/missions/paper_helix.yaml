# The paper's scenario (control-law.md section 13) on the default x500-class airframe:
# take off, fly the cylindrical spiral x = cos(0.5 t), y = sin(0.5 t), z = 1 + 0.2 t with yaw
# 0.3 rad, then land. Positions are local ENU metres about the arming position (z = height).
name: paper_helix
description: Take off to 1 m, fly the paper's spiral (r = 1 m, 0.5 rad/s, climbing 0.2 m/s), land.

vehicle:
  airframe: x500          # offboard_fxt/examples/vehicles/x500.yaml: mass, hover, lag, attitude tau, noise
  max_tilt_deg: 35.0

# Gains from the vehicle: `gains: auto` and `observer: auto` are offboard_fxt.control.tuning.
# flight_gains of the vehicle's thrust lag, attitude time constant and velocity noise (for the x500:
# offboard_fxt/examples/vehicles/x500.yaml): the outer loop's double pole at 0.55 / tau_eff, below
# the attitude loop + motors it commands through, an observer width above the velocity noise, an
# adaptation dead zone, bounds and conditional integration (`mission check` prints the numbers and
# the Theorem-6 bound). The loop models the motors' lag, predicts the state over the loop delay and
# starts the take-off at lift-off; its velocity is the autopilot's with the bias against the
# estimate's own position rate removed (PX4's EKF2 velocity and position disagree by up to 0.1 m/s). The paper's gains (local gain 7.7 1/s) and observer (eps_o
# 0.005 m/s) are for its ideal attitude loop: on a PX4 SIH-like vehicle they limit-cycle.
controller: {name: fxt, gains: auto}
observer: auto
loop: {thrust_lag: true, predict: true, takeoff_gate: true, velocity: fused, feedforward_lead: true,
       tilt_decouple: true}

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
