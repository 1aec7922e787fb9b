# Take off to 1.5 m and hover 20 s; on a fault the runtime holds (no landing).
name: hover_hold_on_fault
vehicle:
  airframe: ../../../sitl_plant/airframes/x500.yaml
  max_tilt_deg: 35.0
# The runtime's failsafe is under test, not the position law: the PX4-style PID baseline gives a
# steady hover, so the setpoint the autopilot holds through the blackout is a hover setpoint.
controller: {name: pid}
frame: {convention: enu, yaw: fixed, yaw_rad: 0.3}
safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 4.0, min_z_m: -0.5, max_z_m: 8.0}
  max_position_error_m: 2.0
  telemetry_timeout_s: 1.0
  fault_action: hold
segments:
  - {type: takeoff, height_m: 1.5, speed_m_s: 0.6}
  - {type: hold, duration_s: 20.0}
  - {type: land, speed_m_s: 0.5}
