# A 2 m square at 1.5 m height, one straight minimum-jerk line per side, facing the direction of
# travel. Positions: local ENU metres about the arming position.
name: square
description: Take off, fly a 2 m square with a short hold at each corner, land.

vehicle: {mass_kg: 2.0, hover_thrust: 0.6, max_tilt_deg: 35.0}
# Gains for the x500-class airframe flown through a PX4-like attitude loop. The paper's gains
# (c1 = c2 = 1, delta = 0.05, k1 = k2 = 2, eps = 0.05) assume the paper's ideal attitude loop;
# on this vehicle, measured in-process at 30 Hz telemetry with case-1 disturbance, they leave a
# 0.09 m RMS limit cycle with the tilt saturated, while this set tracks to 0.008 m (0.04 m with
# 40 ms loop delay). Same structure, a wider nonsingular region and softer reaching law.
# Fixed-time bound (Theorem 6, ideal): 2 + 2 ln 2/0.5 + 2 ln 2/0.5 = 7.55 s.
controller:
  name: fxt
  gains: {c1: 1.0, c2: 1.0, b: 0.5, delta: 0.3, k1: 1.0, k2: 1.0, br: 0.5, k3: 0.3, eps: 0.2}
frame: {convention: enu, yaw: follow, max_yaw_rate_deg_s: 60.0}
safety:
  geofence: {type: box, min_m: [-1.0, -1.0, -0.5], max_m: [3.0, 3.0, 4.0]}
  max_speed_m_s: 2.0
  fault_action: land

segments:
  - {type: takeoff, height_m: 1.5, speed_m_s: 0.5, yaw: keep}
  - {type: goto, point_m: [2.0, 0.0, 1.5], speed_m_s: 1.0}
  - {type: hold, duration_s: 1.0}
  - {type: goto, point_m: [2.0, 2.0, 1.5], speed_m_s: 1.0}
  - {type: hold, duration_s: 1.0}
  - {type: goto, point_m: [0.0, 2.0, 1.5], speed_m_s: 1.0}
  - {type: hold, duration_s: 1.0}
  - {type: goto, point_m: [0.0, 0.0, 1.5], duration_s: 4.0}
  - {type: hold, duration_s: 1.0, yaw_deg: 0.0}
  - {type: land, speed_m_s: 0.4, yaw: keep}
