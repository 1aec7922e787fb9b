"""Simulation of the paper's 6-DOF model: continuous and discrete closed loops
(``closed_loop``), the paper scenario (``scenario``, ``paper``), metrics (``metrics``),
figures (``figures``), the fixed-time sweep (``sweep``) and the ``sim``/``compare`` commands.
"""
