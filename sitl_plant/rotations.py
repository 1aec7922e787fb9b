"""The plant's own rotations: quaternions, matrices, ZYX Euler angles and NED/ENU, FRD/FLU.

The plant is the controller's test oracle, so it does not borrow the controller's frame math: a
sign error there would otherwise be agreed on by both sides. These functions are checked against
``scipy.spatial.transform.Rotation`` (tests/plant/test_rotations.py), not against offboard_fxt.

Conventions: Hamilton quaternions, scalar first ``(w, x, y, z)``, rotating body vectors into the
world frame (``v_world = R(q) v_body``); Euler angles are aerospace ZYX,
``R = Rz(yaw) Ry(pitch) Rx(roll)``. The plant itself is NED/FRD; the ENU/FLU conversions are
for callers that want the other convention (world ``ENU = T NED`` with ``T`` swapping the first
two axes and negating the third; body ``FLU = diag(1, -1, -1) FRD``).

:func:`quat_mul` uses only scalar arithmetic and ``np.array`` so that numba compiles it as is
(:mod:`sitl_plant._kernels`).
"""

from __future__ import annotations

import math

import numpy as np

# ENU <-> NED world axes and FLU <-> FRD body axes: each matrix is its own inverse.
_T_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_B_FLU_FRD = np.diag([1.0, -1.0, -1.0])


def quat_mul(a, b):
    """Hamilton product ``a * b`` of two ``(w, x, y, z)`` quaternions (numba-compilable).

    Parameters
    ----------
    a, b : array_like (4,)

    Returns
    -------
    ndarray (4,)
    """
    a0, a1, a2, a3 = a[0], a[1], a[2], a[3]
    b0, b1, b2, b3 = b[0], b[1], b[2], b[3]
    # scalar: a0 b0 - a.b ; vector: a0 b + b0 a + a x b
    return np.array([
        a0 * b0 - (a1 * b1 + a2 * b2 + a3 * b3),
        a0 * b1 + b0 * a1 + (a2 * b3 - a3 * b2),
        a0 * b2 + b0 * a2 + (a3 * b1 - a1 * b3),
        a0 * b3 + b0 * a3 + (a1 * b2 - a2 * b1),
    ])


def quat_conj(q) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)``: the inverse of a unit quaternion."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def quat_normalize(q) -> np.ndarray:
    """Unit quaternion with ``w >= 0`` (of the pair ``+-q``, the one with the smaller angle).

    Raises
    ------
    ValueError
        If ``q`` is not finite or its norm is below 1e-9.
    """
    v = np.asarray(q, dtype=float)
    n = math.sqrt(float(v @ v)) if np.all(np.isfinite(v)) else math.nan
    if not n >= 1e-9:
        raise ValueError(f"quaternion {v!r} cannot be normalised")
    return v / (-n if v[0] < 0 else n)


def quat_to_rotmat(q) -> np.ndarray:
    """Rotation matrix (body -> world) of a unit quaternion ``(w, x, y, z)``.

    Built as ``R = (w^2 - |v|^2) I + 2 v v^T + 2 w [v]_x`` (Rodrigues in quaternion form).
    """
    w = float(q[0])
    v = np.array([q[1], q[2], q[3]], dtype=float)
    skew = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return (w * w - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) + 2.0 * w * skew


def rotmat_to_quat(R) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)``, ``w >= 0``, of a rotation matrix.

    Of the four candidate squares ``4w^2 = 1 + tr R``, ``4x^2 = 1 + 2 R_00 - tr R``, ... the
    largest is taken as the pivot (numerically the best conditioned), the other components
    follow from the off-diagonal sums and differences.
    """
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    sq = np.array([1.0 + tr, 1.0 + 2 * m[0, 0] - tr, 1.0 + 2 * m[1, 1] - tr, 1.0 + 2 * m[2, 2] - tr])
    i = int(np.argmax(sq))
    p = 0.5 * math.sqrt(max(sq[i], 0.0))  # the pivot component
    d = 0.25 / p
    if i == 0:
        q = [p, (m[2, 1] - m[1, 2]) * d, (m[0, 2] - m[2, 0]) * d, (m[1, 0] - m[0, 1]) * d]
    elif i == 1:
        q = [(m[2, 1] - m[1, 2]) * d, p, (m[0, 1] + m[1, 0]) * d, (m[0, 2] + m[2, 0]) * d]
    elif i == 2:
        q = [(m[0, 2] - m[2, 0]) * d, (m[0, 1] + m[1, 0]) * d, p, (m[1, 2] + m[2, 1]) * d]
    else:
        q = [(m[1, 0] - m[0, 1]) * d, (m[0, 2] + m[2, 0]) * d, (m[1, 2] + m[2, 1]) * d, p]
    return quat_normalize(q)


def euler_zyx_to_quat(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (angles in rad).

    The product of the three elementary rotations ``qz(yaw) * qy(pitch) * qx(roll)``.
    """
    qx = np.array([math.cos(roll_rad / 2), math.sin(roll_rad / 2), 0.0, 0.0])
    qy = np.array([math.cos(pitch_rad / 2), 0.0, math.sin(pitch_rad / 2), 0.0])
    qz = np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])
    return quat_mul(quat_mul(qz, qy), qx)


def quat_to_euler_zyx(q) -> tuple[float, float, float]:
    """ZYX Euler angles ``(roll, pitch, yaw)`` [rad] of a unit quaternion ``(w, x, y, z)``.

    Read off the rotation matrix: ``pitch = -asin(R_20)`` (clipped to ``[-pi/2, pi/2]``),
    ``roll = atan2(R_21, R_22)``, ``yaw = atan2(R_10, R_00)``.
    """
    w, x, y, z = (float(c) for c in q)
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = w * w - x * x - y * y + z * z
    r10 = 2 * (x * y + w * z)
    r00 = w * w + x * x - y * y - z * z
    return math.atan2(r21, r22), math.asin(min(1.0, max(-1.0, -r20))), math.atan2(r10, r00)


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped to ``[-pi, pi)`` [rad]."""
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi


def ned_to_enu(v_ned) -> np.ndarray:
    """World vector(s) NED -> ENU (last axis of length 3)."""
    return np.asarray(v_ned, dtype=float) @ _T_ENU_NED.T


def enu_to_ned(v_enu) -> np.ndarray:
    """World vector(s) ENU -> NED (last axis of length 3)."""
    return np.asarray(v_enu, dtype=float) @ _T_ENU_NED.T


def frd_to_flu(v_frd) -> np.ndarray:
    """Body vector(s) FRD -> FLU (last axis of length 3)."""
    return np.asarray(v_frd, dtype=float) @ _B_FLU_FRD


def flu_to_frd(v_flu) -> np.ndarray:
    """Body vector(s) FLU -> FRD (last axis of length 3)."""
    return np.asarray(v_flu, dtype=float) @ _B_FLU_FRD


def q_ned_frd_to_enu_flu(q_ned_frd) -> np.ndarray:
    """Attitude FRD -> NED to FLU -> ENU: ``R_ENU_FLU = T R_NED_FRD B`` as a quaternion."""
    return rotmat_to_quat(_T_ENU_NED @ quat_to_rotmat(q_ned_frd) @ _B_FLU_FRD)


def q_enu_flu_to_ned_frd(q_enu_flu) -> np.ndarray:
    """Attitude FLU -> ENU to FRD -> NED: ``R_NED_FRD = T R_ENU_FLU B`` as a quaternion."""
    return rotmat_to_quat(_T_ENU_NED @ quat_to_rotmat(q_enu_flu) @ _B_FLU_FRD)
