"""Attitude loop of the paper's model (control-law.md sections 4, 10, 11): the same sliding-mode
laws per Euler channel, with ``F`` the gyroscopic coupling and ``G = 1/I``.

The kernel is pure and compiled; the simulators call it at every integration stage.
"""

from __future__ import annotations

from offboard_fxt._jit import njit
from offboard_fxt.control.functions import channel_law


@njit(cache=True)
def attitude_coupling(rates, inertia, f_out):
    """Known attitude drift ``F`` of eq (2) / section 4 [rad/s^2].

    ``F = ((Iy-Iz)/Ix theta' psi', (Iz-Ix)/Iy phi' psi', (Ix-Iy)/Iz phi' theta')`` with the Euler
    rates used as body rates, as in the paper's model family.

    Parameters
    ----------
    rates : ndarray (3,)
        ``(phi', theta', psi')`` [rad/s].
    inertia : ndarray (3,)
        ``(Ix, Iy, Iz)`` [kg m^2].
    f_out : ndarray (3,)
        Receives ``F``.
    """
    ix, iy, iz = inertia[0], inertia[1], inertia[2]
    f_out[0] = (iy - iz) / ix * rates[1] * rates[2]
    f_out[1] = (iz - ix) / iy * rates[0] * rates[2]
    f_out[2] = (ix - iy) / iz * rates[0] * rates[1]


@njit(cache=True)
def attitude_torques(kind, g, att, rates, att_ref, datt_ref, ddatt_ref, dhat, inertia, f_buf,
                     tau_out, s_out):
    """Attitude law (57) (or the baseline of the same ``kind``): torques per Euler channel.

    ``u_j = I_j (acc_j - F_j)`` with ``acc_j`` from
    :func:`~offboard_fxt.control.functions.channel_law` (``G = 1/I``).

    Parameters
    ----------
    kind : int
        ``KIND_*`` of :mod:`offboard_fxt.control.functions`.
    g : ndarray (9,)
        Attitude gains (layout of ``channel_law``).
    att, rates : ndarray (3,)
        ``(phi, theta, psi)`` [rad] and their rates [rad/s].
    att_ref, datt_ref, ddatt_ref : ndarray (3,)
        Reference ``(phi_r, theta_r, psi_d)`` and its first two derivatives.
    dhat : ndarray (3,)
        Observer estimate of the angular-acceleration disturbance [rad/s^2].
    inertia : ndarray (3,)
        ``(Ix, Iy, Iz)`` [kg m^2].
    f_buf : ndarray (3,)
        Scratch; receives ``F``.
    tau_out, s_out : ndarray (3,)
        Receive the torques ``(u2, u3, u4)`` [N m] and the sliding variables.
    """
    attitude_coupling(rates, inertia, f_buf)
    for j in range(3):
        acc, s = channel_law(kind, g, att[j] - att_ref[j], rates[j] - datt_ref[j], ddatt_ref[j],
                             dhat[j])
        tau_out[j] = inertia[j] * (acc - f_buf[j])
        s_out[j] = s
