"""Pure control core (no I/O): helper functions and per-channel laws (``functions``), the
adaptive observer (``observer``), the sliding-mode position controllers (``controllers``), the
attitude law (``attitude``), convergence-time bounds (``bounds``), gains/limits with their
schema (``config``) and the factory (``factory.make_position_controller``).
"""
