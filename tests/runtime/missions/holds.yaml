# Steady flight: take off to 2 m, hold 20 s, a 2 m goto, hold 20 s, land, on PX4 SIH's quadx as
# EKF2 reports it (sih_quadx_ekf2) with the bundled vehicle file's gains, observer and loop and a
# 3 deg hold activity budget (PX4's own controller's activity there; the hold-activity tests).
name: holds
vehicle: {airframe: sih_quadx_ekf2, max_tilt_deg: 35.0}
controller: {name: fxt, gains: auto}
observer: auto
loop: {thrust_lag: true, predict: true, takeoff_gate: true, velocity: auto, feedforward_lead: true,
       tilt_decouple: true,
       tilt_activity_max_deg: 3.0}
frame: {convention: enu, yaw: keep}
safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 5.0, min_z_m: -0.5, max_z_m: 6.0}
  max_tilt_deg: 35.0
  max_speed_m_s: 2.0
  max_position_error_m: 1.5
  telemetry_timeout_s: 0.5
  fault_action: land
segments:
  - {type: takeoff, height_m: 2.0, speed_m_s: 0.5}
  - {type: hold, duration_s: 20.0}
  - {type: goto, point_m: [2.0, 0.0, 2.0], duration_s: 4.0}
  - {type: hold, duration_s: 20.0}
  - {type: land, speed_m_s: 0.5}
