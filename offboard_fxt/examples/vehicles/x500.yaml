# Controller-side data of the bundled x500-class quadrotor (the plant's sitl_plant/airframes/x500.yaml
# is the plant's own file; this one is what the controller believes about the vehicle), in the
# format `offboard-fxt identify` writes. Sources:
#   mass_kg, g_m_s2, hover_thrust: the airframe's take-off mass, gravity and MPC_THR_HOVER (x500.yaml)
#   thrust_lag_s: mean of the motors' spin-up 12.5 ms and spin-down 25 ms time constants (x500.yaml)
#   attitude_tau_s: 63 % rise of a 5 deg tilt step through PX4's default attitude + rate loop on
#     the plant, 0.163 s (scripts/bench_robust.py, FAMILY)
#   velocity_noise_m_s: a PX4-class EKF2 velocity estimate (PX4 SIH log: 0.021 m/s), sizing the
#     observer; no position_noise_m: the bundled x500 plant reports its truth, so nothing in the
#     estimate moves like the vehicle and the rule leaves the outer pole where the lags put it
#     (state both from `offboard-fxt identify` for a real vehicle)
# gains: offboard_fxt.control.tuning.flight_gains from these numbers (`offboard-fxt mission check`
# prints them and their Theorem-6 bound).
vehicle:
  mass_kg: 2.0
  g_m_s2: 9.81
  hover_thrust: 0.6
  max_tilt_deg: 35.0
  thrust_lag_s: 0.01875
  attitude_tau_s: 0.16
  velocity_noise_m_s: 0.02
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
