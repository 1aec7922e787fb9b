# Controller-side data of an ArduCopter SITL quad (GUIDED_NOGPS, thrust = collective), in the
# format `offboard-fxt identify` writes. Sources:
#   mass_kg, g_m_s2: the SITL frame model's 3.0 kg and 9.81 m/s^2
#   hover_thrust: 0.361, the collective that held hover in four real ArduCopter SITL runs
#     (shared/design/mavlink.md 8.2)
#   thrust_lag_s: the SITL motors' 10 ms time constant
#   attitude_tau_s: 63 % rise of a 5 deg tilt step through ArduCopter's attitude loop on the
#     plant, 0.22 s (scripts/bench_robust.py, FAMILY)
#   velocity_noise_m_s, position_noise_m: EKF3's LOCAL_POSITION_NED velocity and position
#     residual after a 1 s fit in the real log, 0.0001-0.001 m/s and 0.0001 m (the rule's eps_o
#     floor of 0.03 m/s applies; the noise leaves the outer pole where the lags put it)
# gains: offboard_fxt.control.tuning.flight_gains from these numbers (`offboard-fxt mission check`).
vehicle:
  mass_kg: 3.0
  g_m_s2: 9.81
  hover_thrust: 0.361
  max_tilt_deg: 35.0
  thrust_lag_s: 0.01
  attitude_tau_s: 0.22
  velocity_noise_m_s: 0.0005
  position_noise_m: 0.0001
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
