"""sitl_plant: a lightweight Python quadrotor that answers MAVLink like PX4/ArduPilot SITL."""
