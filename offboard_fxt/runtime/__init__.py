"""The offboard process: phase machine, safety supervisor, telemetry-driven control loop, flight
log and summary, figures, and the ``fly`` / ``demo`` / ``plot`` commands."""
