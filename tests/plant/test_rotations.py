"""The plant's own rotations (sitl_plant.rotations) against scipy.spatial.transform.Rotation.

scipy is the independent reference: its quaternions are scalar last ``(x, y, z, w)`` and its
``"ZYX"`` (intrinsic, upper case) Euler sequence is the aerospace yaw-pitch-roll one. Tolerance
1e-12: every function is a handful of float operations on unit-size numbers (rounding ~1e-15),
away from gimbal lock (|pitch| < 89.9 deg for the Euler read-back).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from sitl_plant import rotations as rot

TOL = 1e-12
_f = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.tuples(_f, _f, _f, _f).map(np.array).filter(lambda q: np.linalg.norm(q) > 0.1).map(
    lambda q: q / np.linalg.norm(q))
vecs = st.tuples(*(st.floats(-100.0, 100.0, allow_nan=False),) * 3).map(np.array)
angles = st.floats(-math.pi, math.pi, allow_nan=False)
pitches = st.floats(-math.radians(89.9), math.radians(89.9), allow_nan=False)


def _scipy(q_wxyz) -> Rotation:
    return Rotation.from_quat([q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0]])


def _same_rotation(q_a, q_b) -> bool:
    # q and -q are the same rotation
    return min(np.abs(q_a - q_b).max(), np.abs(q_a + q_b).max()) < TOL


@settings(max_examples=200, deadline=None)
@given(quats, vecs)
def test_rotation_matrix_rotates_body_vectors_as_scipy_does(q, v):
    # GIVEN a random unit quaternion WHEN turned into a matrix THEN R v equals scipy's apply(v)
    assert np.allclose(rot.quat_to_rotmat(q), _scipy(q).as_matrix(), rtol=0, atol=TOL)
    assert np.allclose(rot.quat_to_rotmat(q) @ v, _scipy(q).apply(v), rtol=0, atol=100 * TOL)


@settings(max_examples=200, deadline=None)
@given(quats, quats)
def test_product_composes_as_scipy(a, b):
    # GIVEN two rotations THEN a * b is scipy's composition a then-body b (a * b)
    ref = (_scipy(a) * _scipy(b)).as_quat()
    assert _same_rotation(rot.quat_mul(a, b), np.array([ref[3], ref[0], ref[1], ref[2]]))
    assert _same_rotation(rot.quat_mul(a, rot.quat_conj(a)), np.array([1.0, 0.0, 0.0, 0.0]))


@settings(max_examples=200, deadline=None)
@given(quats)
def test_matrix_to_quaternion_is_canonical_and_matches_scipy(q):
    r = rot.rotmat_to_quat(_scipy(q).as_matrix())
    assert r[0] >= 0.0
    assert _same_rotation(r, q)
    assert abs(np.linalg.norm(r) - 1.0) < TOL


@settings(max_examples=200, deadline=None)
@given(angles, pitches, angles)
def test_euler_zyx_round_trip_matches_scipy(roll, pitch, yaw):
    # GIVEN aerospace ZYX angles WHEN converted to a quaternion THEN scipy's "ZYX" agrees, and
    # reading the angles back gives them again
    q = rot.euler_zyx_to_quat(roll, pitch, yaw)
    ref = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    assert _same_rotation(q, np.array([ref[3], ref[0], ref[1], ref[2]]))
    r, p, y = rot.quat_to_euler_zyx(q)
    # 1e-9 for the angles: asin near +-89.9 deg amplifies rounding by 1/cos(pitch) ~ 600
    assert abs(rot.wrap_pi(r - roll)) < 1e-9 and abs(p - pitch) < 1e-9 and abs(rot.wrap_pi(y - yaw)) < 1e-9


@pytest.mark.filterwarnings("ignore:Gimbal lock")  # such draws are assumed away below
@settings(max_examples=200, deadline=None)
@given(quats)
def test_euler_read_back_matches_scipy(q):
    yaw, pitch, roll = _scipy(q).as_euler("ZYX")
    assume(abs(pitch) < math.radians(89.0))
    r, p, y = rot.quat_to_euler_zyx(q)
    assert abs(rot.wrap_pi(r - roll)) < 1e-10 and abs(p - pitch) < 1e-10 and abs(rot.wrap_pi(y - yaw)) < 1e-10


# The frame changes, as rotations scipy builds from their definitions: ENU from NED is pi about
# (1, 1, 0)/sqrt2 (x <-> y, z -> -z); FLU from FRD is pi about x.
_T = Rotation.from_rotvec(math.pi * np.array([1.0, 1.0, 0.0]) / math.sqrt(2))
_B = Rotation.from_rotvec([math.pi, 0.0, 0.0])


@settings(max_examples=200, deadline=None)
@given(vecs)
def test_ned_enu_and_frd_flu_vectors_match_scipy(v):
    assert np.allclose(rot.ned_to_enu(v), _T.apply(v), rtol=0, atol=100 * TOL)
    assert np.allclose(rot.enu_to_ned(v), _T.inv().apply(v), rtol=0, atol=100 * TOL)
    assert np.allclose(rot.frd_to_flu(v), _B.apply(v), rtol=0, atol=100 * TOL)
    assert np.allclose(rot.flu_to_frd(v), _B.inv().apply(v), rtol=0, atol=100 * TOL)
    assert np.allclose(rot.enu_to_ned(rot.ned_to_enu(v)), v, rtol=0, atol=0)


@settings(max_examples=200, deadline=None)
@given(quats, vecs)
def test_attitude_frame_change_matches_scipy(q, v):
    # GIVEN an attitude FRD -> NED WHEN expressed FLU -> ENU THEN it is T * q * B in scipy's
    # terms, and a body vector rotated either way lands on the same world vector
    q_enu = rot.q_ned_frd_to_enu_flu(q)
    ref = (_T * _scipy(q) * _B).as_quat()
    assert _same_rotation(q_enu, np.array([ref[3], ref[0], ref[1], ref[2]]))
    world_ned = rot.quat_to_rotmat(q) @ v
    assert np.allclose(rot.quat_to_rotmat(q_enu) @ rot.frd_to_flu(v), rot.ned_to_enu(world_ned),
                       rtol=0, atol=1000 * TOL)
    assert _same_rotation(rot.q_enu_flu_to_ned_frd(q_enu), q)


def test_normalize_refuses_zero_and_nan_and_picks_w_non_negative():
    assert np.array_equal(rot.quat_normalize([-2.0, 0.0, 0.0, 0.0]), [1.0, 0.0, 0.0, 0.0])
    for bad in ([0.0, 0.0, 0.0, 0.0], [math.nan, 0.0, 0.0, 1.0], [math.inf, 0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="cannot be normalised"):
            rot.quat_normalize(bad)


def test_wrap_pi_range():
    assert rot.wrap_pi(math.pi) == -math.pi
    assert rot.wrap_pi(3 * math.pi / 2) == -math.pi / 2
