"""Quadrotor model parameters of control-law.md section 2 and 13 (the paper's Euler model).

The paper's model (1)-(2) uses Euler-angle rates as body rates; the bundled MAVLink plant
(``sitl_plant.physics``) uses a quaternion rigid body instead and its own airframe files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G_M_S2 = 9.8
"""Gravity of the paper's model [m/s^2] (control-law.md section 13)."""


@dataclass(frozen=True)
class QuadParams:
    """Rigid-body parameters of the paper's model (control-law.md eq (1)-(2), section 13).

    Attributes
    ----------
    mass_kg : float
        Mass ``m`` [kg].
    g_m_s2 : float
        Gravity ``g`` [m/s^2].
    inertia_kg_m2 : tuple of 3 floats
        ``(Ix, Iy, Iz)`` [kg m^2].
    arm_m : float
        Arm length ``l`` [m], used only by the rotor-force-difference variant.
    drag_lin : tuple of 3 floats
        Optional translational drag coefficients ``K_i`` [N s/m]; 0 disables (default).
    drag_ang : tuple of 3 floats
        Optional rotational drag coefficients [N m s/rad]; 0 disables (default).
    """

    mass_kg: float = 2.0
    g_m_s2: float = G_M_S2
    inertia_kg_m2: tuple[float, float, float] = (1.25, 1.25, 2.5)
    arm_m: float = 0.2
    drag_lin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag_ang: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (self.mass_kg > 0 and np.isfinite(self.mass_kg)):
            raise ValueError(f"mass_kg must be a positive finite number, got {self.mass_kg!r}")
        if not all(i > 0 and np.isfinite(i) for i in self.inertia_kg_m2):
            raise ValueError(f"inertia_kg_m2 must be positive, got {self.inertia_kg_m2!r}")


PAPER_QUAD = QuadParams()
"""The default body of control-law.md section 13 (m = 2 kg, Ix = Iy = 1.25, Iz = 2.5 kg m^2)."""
