# A 2 m square at 1.5 m height, one straight minimum-jerk line per side, facing the direction of
# travel. Positions: local ENU metres about the arming position.
name: square
description: Take off, fly a 2 m square with a short hold at each corner, land.

vehicle: {mass_kg: 2.0, hover_thrust: 0.6, max_tilt_deg: 35.0}
controller: {name: fxt}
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
