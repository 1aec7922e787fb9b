# Take off to 1 m, 8 s of a 0.5 m spiral, land, with the paper's FxT gains: the link sweeps.
name: fault_helix
vehicle:
  airframe: ../../../sitl_plant/airframes/x500.yaml
  max_tilt_deg: 35.0
controller: {name: fxt}
frame: {convention: enu, yaw: fixed, yaw_rad: 0.3}
safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 4.0, min_z_m: -0.5, max_z_m: 8.0}
  # 2.5 m (not the 1.5 m of the runtime tests): under heavy machine load the plant lags its
  # clock and a nominal hover can swing ~1.5 m; the fault under test, not the load, must decide.
  max_position_error_m: 2.5
  telemetry_timeout_s: 0.5
  fault_action: hold
segments:
  - {type: takeoff, height_m: 1.0, speed_m_s: 0.5}
  - type: helix
    centre_m: [0.0, 0.0, 1.0]
    radius_m: 0.5
    angular_rate_rad_s: 0.5
    climb_rate_m_s: 0.1
    duration_s: 8.0
    ramp_s: 2.0
  - {type: land, speed_m_s: 0.5}
