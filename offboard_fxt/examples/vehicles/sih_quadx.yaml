# Controller-side data of PX4's SIH quadx (airframe 10040), in the format `offboard-fxt identify`
# writes. Sources:
#   mass_kg, g_m_s2, hover_thrust: SIH_MASS 1.0 kg, 9.81 m/s^2, m g / (4 SIH_T_MAX) = 0.4905
#     (PX4 v1.16 SIH measured 0.486-0.491, shared/design/mavlink.md 8.1)
#   thrust_lag_s: SIH_T_TAU 0.05 s (the same both ways)
#   attitude_tau_s: 63 % rise of a 5 deg tilt step through PX4's default attitude + rate loop on
#     the plant's SIH model, 0.175 s (scripts/bench_robust.py, FAMILY)
#   velocity_noise_m_s: residual of LOCAL_POSITION_NED velocity after a 1 s local fit in the real
#     PX4 SIH log, 0.021-0.022 m/s (shared/data/real-sitl/px4-v1.16-sih_paper_helix_fxt.csv)
# gains: offboard_fxt.control.tuning.flight_gains from these numbers (`offboard-fxt mission check`).
vehicle:
  mass_kg: 1.0
  g_m_s2: 9.81
  hover_thrust: 0.4905
  max_tilt_deg: 35.0
  thrust_lag_s: 0.05
  attitude_tau_s: 0.175
  velocity_noise_m_s: 0.021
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
