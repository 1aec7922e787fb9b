# TODAY'S CONTROLLER CONFIGURATION, PINNED for the plant's signature test
# (tests/plant/test_signature.py): the shipped missions/paper_helix.yaml as flown on real PX4 v1.16
# SIH and ArduCopter SITL (docs/real-sitl), with its gains, observer and x500 vehicle
# section unchanged. The test asserts that sitl_plant's sih_quadx shows what the real PX4 SIH
# showed with exactly this configuration (the thrust limit cycle). Do not retune it: if the
# controller gains a new setting, pin its legacy value here so this keeps flying today's controller.
name: paper_helix_legacy
description: Take off to 1 m, fly the paper's spiral (r = 1 m, 0.5 rad/s, climbing 0.2 m/s), land.

vehicle:
  airframe: x500          # the vehicle section of the real-SITL flights (2 kg, hover 0.6)
  max_tilt_deg: 35.0

# Gains for the x500-class airframe flown through a PX4-like attitude loop. The paper's gains
# (c1 = c2 = 1, delta = 0.05, k1 = k2 = 2, eps = 0.05) assume the paper's ideal attitude loop;
# on this vehicle, measured in-process at 30 Hz telemetry with case-1 disturbance, they leave a
# 0.09 m RMS limit cycle with the tilt saturated, while this set tracks to 0.008 m (0.04 m with
# 40 ms loop delay). Same structure, a wider nonsingular region and softer reaching law.
# Fixed-time bound (Theorem 6, ideal): 2 + 2 ln 2/0.5 + 2 ln 2/0.5 = 7.55 s.
controller:
  name: fxt
  gains: {c1: 1.0, c2: 1.0, b: 0.5, delta: 0.3, k1: 1.0, k2: 1.0, br: 0.5, k3: 0.3, eps: 0.2}

observer: {tp_s: 2.0, p: 0.5, eps_o: 0.005, gamma: 200.0, mu: 0.001, k0: 0.0}

frame:
  convention: enu
  yaw: fixed
  yaw_rad: 0.3            # psi_d of the paper

safety:
  geofence: {type: cylinder, centre_m: [0.0, 0.0], radius_m: 4.0, min_z_m: -0.5, max_z_m: 8.0}
  max_tilt_deg: 35.0
  max_speed_m_s: 2.0
  max_position_error_m: 1.5
  telemetry_timeout_s: 0.5
  fault_action: land

segments:
  - {type: takeoff, height_m: 1.0, speed_m_s: 0.5}
  - {type: hold, duration_s: 2.0}
  # The spiral starts at angle 0, i.e. (1, 0, 1); a minimum-jerk line takes the vehicle there.
  # 24 s = 2 s phase ramp in + 20 s at 0.5 rad/s + 2 s ramp out.
  - type: helix
    centre_m: [0.0, 0.0, 1.0]
    radius_m: 1.0
    angular_rate_rad_s: 0.5
    climb_rate_m_s: 0.2
    start_angle_rad: 0.0
    duration_s: 24.0
    ramp_s: 2.0
    entry_speed_m_s: 0.5
  - {type: hold, duration_s: 1.0}
  - {type: land, speed_m_s: 0.5}
