"""The paper's scenario (control-law.md section 13): spiral reference and initial state."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_fxt.fieldspec import FieldSpec
from offboard_fxt.types import Reference

PAPER_INITIAL_POS_ENU_M = (0.5, 0.5, 0.5)
"""Initial position of section 13 [m] (initial errors (-0.5, 0.5, -0.5) m)."""

PAPER_INITIAL_EULER_RAD = (0.0, 0.0, 0.0)
"""Initial roll, pitch, yaw of section 13 [rad]."""

PAPER_DURATION_S = 20.0
"""Length of the paper's runs [s]."""

SIM_DURATION = FieldSpec(
    "duration_s", "number", "s", PAPER_DURATION_S, minimum=0.01, maximum=300.0,
    description="Simulated time of a run: at least ten 1 ms plant steps (the metrics need a "
    "record), at most 15 times the paper's 20 s (300 000 recorded steps, about 135 MB a run).")
"""Range of the simulated time of ``sim``, ``compare`` and ``campaign`` runs [s]."""

SIM_CONTROL_RATE = FieldSpec(
    "control_rate_hz", "number", "Hz", 250.0, minimum=1.0, maximum=1000.0,
    description="Position-loop rate of a discrete run: at most one tick per 1 ms plant step.")
"""Range of the position-loop rate of ``sim``, ``compare`` and ``campaign`` [Hz]."""


@dataclass(frozen=True)
class SpiralReference:
    """Cylindrical spiral ``(r cos wt + xc, r sin wt + yc, z0 + climb t)`` with constant yaw.

    Defaults are the section-13 spiral ``x_d = cos(0.5 t)``, ``y_d = sin(0.5 t)``,
    ``z_d = 1 + 0.2 t``, ``psi_d = 0.3 rad``.

    Attributes
    ----------
    radius_m, omega_rad_s, z0_m, climb_m_s, yaw_rad, xc_m, yc_m : float
        Shape of the spiral.
    """

    radius_m: float = 1.0
    omega_rad_s: float = 0.5
    z0_m: float = 1.0
    climb_m_s: float = 0.2
    yaw_rad: float = 0.3
    xc_m: float = 0.0
    yc_m: float = 0.0

    def as_array(self) -> np.ndarray:
        """Parameters in the layout of ``sim._kernels.spiral_reference``."""
        return np.array([self.radius_m, self.omega_rad_s, self.z0_m, self.climb_m_s, self.yaw_rad,
                         self.xc_m, self.yc_m])

    def __call__(self, t_s: float) -> Reference:
        """Reference sample at ``t_s`` [s]."""
        r, w = self.radius_m, self.omega_rad_s
        c, s = math.cos(w * t_s), math.sin(w * t_s)
        return Reference(
            t_s,
            (r * c + self.xc_m, r * s + self.yc_m, self.z0_m + self.climb_m_s * t_s),
            (-r * w * s, r * w * c, self.climb_m_s),
            (-r * w * w * c, -r * w * w * s, 0.0),
            yaw_rad=self.yaw_rad,
            jerk_enu_m_s3=(r * w**3 * s, -r * w**3 * c, 0.0),
        )

    def sample_arrays(self, t_s: np.ndarray):
        """Vectorised position, velocity, acceleration and jerk at times ``t_s`` (N,) [s].

        Returns
        -------
        tuple of 4 ndarray (N, 3)
        """
        t = np.asarray(t_s, dtype=float)
        r, w = self.radius_m, self.omega_rad_s
        c, s = np.cos(w * t), np.sin(w * t)
        z = np.zeros_like(t)
        pos = np.stack([r * c + self.xc_m, r * s + self.yc_m, self.z0_m + self.climb_m_s * t], -1)
        vel = np.stack([-r * w * s, r * w * c, z + self.climb_m_s], -1)
        acc = np.stack([-r * w * w * c, -r * w * w * s, z], -1)
        jerk = np.stack([r * w**3 * s, -r * w**3 * c, z], -1)
        return pos, vel, acc, jerk


PAPER_REFERENCE = SpiralReference()
"""The spiral of section 13."""

