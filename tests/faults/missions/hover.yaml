# Take off to 1 m, hover 3 s, land: the short flight most fault scenarios interrupt.
name: fault_hover
vehicle:
  airframe: ../../../sitl_plant/airframes/x500.yaml
  max_tilt_deg: 35.0
# FxT with the softer gains of the runtime's loopback missions: the paper's set leaves a ~0.1 m
# limit cycle against a PX4-like attitude loop and loses stability with ~0.1 s of loop delay,
# which a loaded machine adds; the faults under test, not that margin, must decide the outcome.
controller:
  name: fxt
  gains: {c1: 0.5, c2: 0.5, k1: 1.0, k2: 1.0, eps: 0.2}
observer: {eps_o: 0.05, gamma: 50.0}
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
  - {type: hold, duration_s: 3.0}
  - {type: land, speed_m_s: 0.5}
