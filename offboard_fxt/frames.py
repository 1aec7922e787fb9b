"""Frames, rotations and the one place where NED/FRD meets the internal ENU/FLU.

Internal: world ENU, body FLU. MAVLink (PX4, ArduPilot): world NED, body FRD. Quaternions are
Hamilton, scalar first ``(w, x, y, z)``, rotating body vectors into the world frame
(``v_world = q * v_body * q^-1``). Euler angles are aerospace ZYX (yaw, then pitch, then roll) in
whichever frame pair they are stated.

Exact relations (mavlink.md section 4):

* world vectors: ``[e, n, u] = [y, x, -z]_NED`` (the matrix ``T`` is its own inverse);
* body vectors: ``FLU = diag(1, -1, -1) FRD`` (``B``, its own inverse);
* attitude: ``q_ENU_FLU = q_T * q_NED_FRD * q_B`` with ``q_T = (0, 1/sqrt2, 1/sqrt2, 0)`` and
  ``q_B = (0, 1, 0, 0)``; the same formula converts back;
* Euler: ``psi_ENU = pi/2 - psi_NED``, ``theta_FLU = -theta_FRD``, ``phi_FLU = phi_FRD``.
"""

from __future__ import annotations

import math

import numpy as np

_S = math.sqrt(0.5)
Q_T = np.array([0.0, _S, _S, 0.0])  # pi about (1, 1, 0)/sqrt2: ENU <-> NED
Q_B = np.array([0.0, 1.0, 0.0, 0.0])  # pi about x: FLU <-> FRD
_T = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_B = np.array([1.0, -1.0, -1.0])


# --------------------------------------------------------------------------- quaternions
def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of two ``(w, x, y, z)`` quaternions.

    Parameters
    ----------
    a, b : array_like (4,)
        Quaternions, scalar first.

    Returns
    -------
    ndarray (4,)
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse for a unit quaternion) of ``(w, x, y, z)``."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with non-negative scalar part (the canonical one of the pair +-q).

    Raises
    ------
    ValueError
        If ``q`` is not finite or has (near) zero norm.
    """
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {q!r} cannot be normalised")
    q = q / n
    return -q if q[0] < 0 else q


def quat_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R`` (body -> world) of a unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def body_up_enu(q) -> tuple[float, float, float]:
    """Body up axis (FLU z) in the world frame (ENU) of a unit quaternion ``(w, x, y, z)``.

    The third column of :func:`quat_to_rotmat`, the same arithmetic, as three floats: the thrust
    direction is all a position loop needs of the attitude, and a control tick asks for it
    several times (building the matrix costs about ten times as much).

    Parameters
    ----------
    q : ndarray (4,) or sequence of 4 floats
        Attitude, body FLU -> world ENU.

    Returns
    -------
    tuple of 3 floats
        Unit vector (for a unit ``q``), ENU.
    """
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    return 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)


def rotmat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)``, ``w >= 0``, of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    return quat_normalize(np.array(q))


def euler_zyx_to_quat(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Quaternion of ZYX Euler angles, ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    roll_rad, pitch_rad, yaw_rad : float
        Euler angles [rad].

    Returns
    -------
    ndarray (4,)
        ``(w, x, y, z)``.
    """
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def roll_pitch_of_axis(zx: float, zy: float, zz: float, yaw_rad: float) -> tuple[float, float]:
    """ZYX roll and pitch [rad] whose body up axis (FLU z) at ``yaw_rad`` [rad] is the unit
    vector ``(zx, zy, zz)`` (ENU): the inverse of :func:`body_up_enu` of
    :func:`euler_zyx_to_quat` for a given yaw, as eq (3) computes the desired attitude.

    Parameters
    ----------
    zx, zy, zz : float
        Thrust axis, unit length, ENU.
    yaw_rad : float
        Yaw [rad].

    Returns
    -------
    roll_rad, pitch_rad : float
    """
    sp, cp = math.sin(yaw_rad), math.cos(yaw_rad)
    roll = math.asin(max(-1.0, min(1.0, zx * sp - zy * cp)))
    pitch = math.atan2(zx * cp + zy * sp, zz)
    return roll, pitch


def quat_to_euler_zyx(q: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles ``(roll, pitch, yaw)`` [rad] of a unit quaternion ``(w, x, y, z)``.

    Pitch is clipped to ``[-pi/2, pi/2]`` (gimbal lock is a property of Euler angles, not of
    the quaternion).
    """
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to ``[-pi, pi)`` [rad]."""
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi


def unwrap_near(angle_rad: float, previous_rad: float) -> float:
    """Return ``angle_rad + 2*pi*k`` closest to ``previous_rad`` (continuous yaw, no wrap jumps)."""
    return previous_rad + wrap_pi(angle_rad - previous_rad)


# --------------------------------------------------------------------------- NED <-> ENU
def ned_to_enu(v_ned: np.ndarray) -> np.ndarray:
    """World vector NED -> ENU: ``[e, n, u] = [y, x, -z]``."""
    v = np.asarray(v_ned, dtype=float)
    return np.array([v[1], v[0], -v[2]])


def enu_to_ned(v_enu: np.ndarray) -> np.ndarray:
    """World vector ENU -> NED: ``[n, e, d] = [y, x, -z]``."""
    v = np.asarray(v_enu, dtype=float)
    return np.array([v[1], v[0], -v[2]])


def frd_to_flu(v_frd: np.ndarray) -> np.ndarray:
    """Body vector FRD -> FLU: ``(x, -y, -z)``."""
    return np.asarray(v_frd, dtype=float) * _B


def flu_to_frd(v_flu: np.ndarray) -> np.ndarray:
    """Body vector FLU -> FRD: ``(x, -y, -z)``."""
    return np.asarray(v_flu, dtype=float) * _B


def q_ned_frd_to_enu_flu(q_ned_frd: np.ndarray) -> np.ndarray:
    """Attitude quaternion FRD->NED to FLU->ENU (both ``(w, x, y, z)``)."""
    return quat_normalize(quat_mul(quat_mul(Q_T, q_ned_frd), Q_B))


def q_enu_flu_to_ned_frd(q_enu_flu: np.ndarray) -> np.ndarray:
    """Attitude quaternion FLU->ENU to FRD->NED (both ``(w, x, y, z)``)."""
    return quat_normalize(quat_mul(quat_mul(Q_T, q_enu_flu), Q_B))


def yaw_ned_to_enu(yaw_ned_rad: float) -> float:
    """Heading NED (0 = north, clockwise) -> yaw ENU (0 = east, counter-clockwise), wrapped."""
    return wrap_pi(math.pi / 2 - yaw_ned_rad)


def yaw_enu_to_ned(yaw_enu_rad: float) -> float:
    """Yaw ENU -> heading NED, wrapped (the relation is its own inverse)."""
    return wrap_pi(math.pi / 2 - yaw_enu_rad)
