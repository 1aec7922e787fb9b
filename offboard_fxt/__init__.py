"""offboard-fxt: adaptive predefined-time disturbance observer + nonsingular fixed-time
sliding-mode position loop for quadrotors, flown offboard over MAVLink."""

__version__ = "0.1.0"
