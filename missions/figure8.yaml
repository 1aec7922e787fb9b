# A horizontal figure-eight (lemniscate of Gerono) 4 m x 2 m at 1.5 m, two loops, nose along the
# path. Positions: local ENU metres about the arming position.
name: figure8
description: Take off, fly two figure-eight loops facing the direction of travel, land.

vehicle: {mass_kg: 2.0, hover_thrust: 0.6, max_tilt_deg: 35.0}
controller:
  name: fxt
observer: {tp_s: 2.0}
frame: {convention: enu, yaw: fixed, yaw_deg: 0.0}
safety:
  geofence: {type: box, min_m: [-3.0, -2.0, -0.5], max_m: [3.0, 2.0, 3.0]}
  max_tilt_deg: 30.0
  max_speed_m_s: 2.5

segments:
  - {type: takeoff, height_m: 1.5, speed_m_s: 0.5}
  - type: figure8
    centre_m: [0.0, 0.0, 1.5]
    half_width_m: [2.0, 1.0]         # 4 m long, 2 m wide
    rotation_deg: 0.0
    angular_rate_rad_s: 0.5          # one loop every 12.6 s
    duration_s: 27.133               # phase swept = rate * (duration - ramp): 2 loops = 4 pi rad
    ramp_s: 2.0
    yaw: follow
  - {type: hold, duration_s: 1.0}
  - {type: land, speed_m_s: 0.4}
