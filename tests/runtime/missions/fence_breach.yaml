# Take off, then fly 2 m east through a 1 m geofence: the supervisor must hold, then land.
name: fence_breach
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
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 1.0, min_z_m: -0.5, max_z_m: 8.0}
  max_position_error_m: 2.0
  telemetry_timeout_s: 1.0
  fault_action: land
segments:
  - {type: takeoff, height_m: 1.0, speed_m_s: 0.5}
  - {type: goto, point_m: [2.0, 0.0, 1.0], speed_m_s: 0.8}
  - {type: land, speed_m_s: 0.5}
