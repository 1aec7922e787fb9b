"""MAVLink boundary: URLs, pymavlink and MAVSDK backends, PX4/ArduPilot dialects, telemetry
decoding into the internal frame, the thrust model and checked SET_ATTITUDE_TARGET encoding."""
