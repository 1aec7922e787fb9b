"""In-process flights: a controller against the bundled plant with no sockets.

This layer sits above the runtime (``offboard_fxt.runtime``: state machine, supervisor, logs)
and the plant (``sitl_plant``): it is the only part of ``offboard_fxt`` besides the CLI that
imports the plant. :mod:`~offboard_fxt.flights.mission` flies a mission through the runtime's
plan and supervisor; :mod:`~offboard_fxt.flights.single` and :mod:`~offboard_fxt.flights.batch`
fly the study's flights one at a time (the reference) and many at once (the same kernels).
"""
