# Controller-side data of PX4's SIH quadx (airframe 10040) as EKF2 reports it, in the format
# `offboard-fxt identify` writes: sih_quadx.yaml with the noise figures of EKF2's error against
# SIH's truth (the vehicle of the plant airframe sih_quadx_ekf2). Sources:
#   mass_kg, g_m_s2, hover_thrust: SIH_MASS 1.0 kg, 9.81 m/s^2, m g / (4 SIH_T_MAX) = 0.4905
#     (PX4 v1.16 SIH measured 0.486-0.491, shared/design/mavlink.md 8.1)
#   thrust_lag_s: SIH_T_TAU 0.05 s (the same both ways)
#   attitude_tau_s: 63 % rise of a 5 deg tilt step through PX4's default attitude + rate loop on
#     the plant's SIH model, 0.175 s (scripts/bench_robust.py, FAMILY)
#   velocity_noise_m_s, position_noise_m: EKF2's error against SIH's truth in four real take-offs
#     (px4-v1.16-sih_takeoff_*, 5 s of flight each, 30 Hz), residual std after a 1 s local fit,
#     the largest axis: velocity 0.023 m/s east-west (0.009 north-south, 0.017 vertical),
#     position 0.0031 m (0.0025, 0.0029); the reported velocity alone measured the same way in
#     a smooth real flight: 0.021-0.022 m/s
# gains: offboard_fxt.control.tuning.flight_gains from these numbers (`offboard-fxt mission check`):
#   the outer pole at alpha 0.55 (hold tilt activity 5.5 deg predicted for this noise; PX4's own
#   controller: 3.1); the velocity path the rule gives is fused, bias time 0.3 s. A loop line
#   `tilt_activity_max_deg: 3.0` lowers the pole to alpha 0.27 for 3 deg, at about 40 % more
#   tracking RMSE (docs/results.md, steady flight).
vehicle:
  mass_kg: 1.0
  g_m_s2: 9.81
  hover_thrust: 0.4905
  max_tilt_deg: 35.0
  thrust_lag_s: 0.05
  attitude_tau_s: 0.175
  velocity_noise_m_s: 0.023
  position_noise_m: 0.0031
controller:
  name: fxt
  gains: auto
observer: auto
loop:
  thrust_lag: true
  predict: true
  takeoff_gate: true
  velocity: fused
  feedforward_lead: true
  tilt_decouple: true
