# Waypoints passed through on one minimum-jerk quintic spline (no stop at the intermediate points),
# with a hold and a climb. Positions: local ENU metres about the arming position.
name: waypoints
description: Take off, pass through five waypoints on a smooth spline, hold, return, land.

vehicle: {airframe: x500, max_tilt_deg: 35.0}  # offboard_fxt/examples/vehicles/x500.yaml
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
