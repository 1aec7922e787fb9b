# Waypoints passed through on one minimum-jerk quintic spline (no stop at the intermediate points),
# with a hold and a climb. Positions: local ENU metres about the arming position.
name: waypoints
description: Take off, pass through five waypoints on a smooth spline, hold, return, land.

vehicle: {mass_kg: 2.0, hover_thrust: 0.6, max_tilt_deg: 35.0}
controller: {name: fxt}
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
