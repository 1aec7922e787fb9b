# x500-class quadrotor (Holybro X500 geometry, PX4 gz x500 motor constants).
# Body FRD: x forward, y right, z down. Rotor numbering and spin follow PX4's quad-x layout.
name: x500
mass_kg: 2.0                      # take-off mass [kg]
g_m_s2: 9.81                      # gravity [m/s^2]
inertia_kg_m2: [0.0217, 0.0217, 0.040]   # principal inertia (Ixx, Iyy, Izz) [kg m^2]
hover_thrust: 0.60                # normalised command that produces m*g (MPC_THR_HOVER) [-]
thrust_model_factor: 0.0          # 0 = linear thrust(u) as PX4 assumes, 1 = quadratic (THR_MDL_FAC) [-]
motor_tau_up_s: 0.0125            # first-order motor lag, spinning up [s]
motor_tau_down_s: 0.025           # first-order motor lag, spinning down [s]
yaw_moment_m: 0.016               # rotor drag torque per newton of thrust [N m / N]
drag_lin_n_s_m: [0.25, 0.25, 0.25]  # linear translational drag (world axes, vs air) [N s/m]
drag_ang_n_m_s: [0.002, 0.002, 0.002]  # linear rotational drag [N m s/rad]
rotors:                           # position in body FRD [m], spin seen from above
  - {x_m: 0.1768, y_m: 0.1768, spin: ccw}    # 1 front right
  - {x_m: -0.1768, y_m: -0.1768, spin: ccw}  # 2 rear left
  - {x_m: 0.1768, y_m: -0.1768, spin: cw}    # 3 front left
  - {x_m: -0.1768, y_m: 0.1768, spin: cw}    # 4 rear right
