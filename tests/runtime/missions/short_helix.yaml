# A short version of the paper mission for loopback tests: take off to 1 m, 8 s of a 0.5 m
# spiral, land. Positions are ENU metres about the arming position.
name: short_helix
vehicle:
  airframe: ../../../sitl_plant/airframes/x500.yaml
  max_tilt_deg: 35.0
# FxT with softer gains than the paper's: against a PX4-like attitude loop the paper's set leaves
# a ~0.1 m limit cycle and loses stability with about 0.1 s of loop delay (in-process, same plant).
controller:
  name: fxt
  gains: {c1: 0.5, c2: 0.5, k1: 1.0, k2: 1.0, eps: 0.2}
# a smoother observer than the paper's (eps_o 0.005, gamma 200), for the same reason
observer: {eps_o: 0.05, gamma: 50.0}
frame: {convention: enu, yaw: fixed, yaw_rad: 0.3}
safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 4.0, min_z_m: -0.5, max_z_m: 8.0}
  max_position_error_m: 2.0
  telemetry_timeout_s: 1.0
  fault_action: land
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
