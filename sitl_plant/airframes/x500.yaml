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

# Landing gear of PX4's Gazebo x500 (PX4-gazebo-models x500_base/model.sdf): two skids, boxes
# 0.25 m long at y = +-0.132 m whose lower edge is 0.2195 + 0.0075 m below the body origin (the
# centre of mass); feet at their ends. Tip angle atan(0.125 / 0.227) = 28.8 deg (pitch; roll
# 30.2 deg). Friction: Gazebo's ODE default Coulomb coefficient 1 (the model's empty
# <friction><ode/>), one value, so static = kinetic. Leg deflection under the weight assumed 2 mm.
# No estimate section: the plant reports the truth (a Gazebo EKF2's ground drift was not
# measured).
landing_gear:
  foot_x_m: 0.125
  foot_y_m: 0.132
  foot_z_m: 0.227
  friction_static: 1.0
  friction_kinetic: 1.0
  deflection_m: 0.002
