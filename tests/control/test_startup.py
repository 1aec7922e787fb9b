"""The first seconds of a flight in ControlStep: the ground phase, lift-off, the start-up blend.

Pure objects and in-process flights (the plant and its reporting model, no sockets).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt import frames
from offboard_fxt.control.base import PositionController
from offboard_fxt.control.step import ControlStep, LiftOffGate, StartupBlend, StepConfig
from offboard_fxt.trajectory.blend import BlendOffset
from offboard_fxt.types import Reference, VehicleState

vec = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)


@settings(max_examples=200, deadline=None)
@given(dp=vec, dv=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3))
def test_blend_starts_at_the_state_ends_at_the_reference_and_keeps_its_acceleration_budget(dp, dv):
    blend = StartupBlend(accel_max_m_s2=0.6, vertical_accel_max_m_s2=1.0, min_s=1.0, max_s=20.0)
    off = blend.offset(2.0, dp, dv)
    p0, v0, a0, _ = off.eval(2.0)
    np.testing.assert_allclose(p0, dp, atol=1e-12)
    np.testing.assert_allclose(v0, dv, atol=1e-12)
    np.testing.assert_allclose(a0, 0.0, atol=1e-12)
    p1, v1, a1, _ = off.eval(2.0 + off.duration_s)
    for x in (p1, v1, a1):
        np.testing.assert_allclose(x, 0.0, atol=1e-9)
    assert not off.active(2.0 + off.duration_s)
    # each budget holds, the horizontal one and the vertical one, on a fine grid (the durations
    # were chosen on a 41-point one: 2 % slack); north and east share one time (a straight join)
    t_h, t_n, t_v = off.durations_s
    assert t_h == t_n
    grid = np.linspace(2.0, 2.0 + off.duration_s, 401)
    acc_h = [np.linalg.norm(off.eval(t)[2][:2]) for t in grid]
    acc_v = [abs(off.eval(t)[2][2]) for t in grid]
    assert max(acc_h) <= 0.6 * 1.02 or t_h >= 20.0 - 1e-9
    assert max(acc_v) <= 1.0 * 1.02 or t_v >= 20.0 - 1e-9


def test_blend_joins_the_height_on_its_own_time_when_the_offset_is_sideways():
    """A 1 m sideways offset takes 3.2 s to close within the default 0.6 m/s^2 (the quintic's
    peak acceleration is 5.77 d / T^2: 3.10 s, on the 5 % grid of times 3.23); a lift-off's
    0.4 m/s of excess climb alone needs 1.6 s within the vertical 1 m/s^2, and is not stretched
    over the sideways time (the velocity basis peaks at 0.1975 T: with one time for all axes the
    height would run 0.1975 * 0.4 * 3.2 = 0.25 m above the reference, on its own 0.13 m)."""
    off = StartupBlend().offset(0.0, [1.0, 0.0, 0.0], [0.0, 0.0, 0.4])
    t_h, _, t_v = off.durations_s
    assert t_h == pytest.approx(3.23, abs=0.01) and t_v == pytest.approx(1.63, abs=0.01)
    peak_z = max(off.eval(t)[0][2] for t in np.linspace(0.0, off.duration_s, 401))
    assert peak_z == pytest.approx(0.1975 * 0.4 * t_v, rel=1e-3)


def test_blend_derivatives_are_consistent():
    """Velocity, acceleration and jerk are the time derivatives of the position (central
    differences, step 1e-5 s: truncation error ~1e-10 times the next derivative)."""
    off = BlendOffset(0.0, [1.0, -0.5, 0.2], [0.3, 0.0, -0.4], 2.0)
    h = 1e-5
    for t in (0.1, 0.7, 1.3, 1.9):
        for k in range(3):
            lo, hi = off.eval(t - h)[k], off.eval(t + h)[k]
            np.testing.assert_allclose((hi - lo) / (2 * h), off.eval(t)[k + 1], atol=1e-5)


@pytest.mark.parametrize("field", ["accel_max_m_s2", "vertical_accel_max_m_s2", "min_s", "max_s",
                                   "feedback_start", "feedback_ramp_s"])
def test_blend_refuses_non_positive_settings(field):
    with pytest.raises(ValueError, match=field):
        StartupBlend(**{field: 0.0})


def test_blend_refuses_a_feedback_start_above_the_gains():
    with pytest.raises(ValueError, match="feedback_start must be at most 1"):
        StartupBlend(feedback_start=1.2)


def test_feedback_scale_starts_at_its_start_and_returns_to_one_at_the_ramps_end():
    b = StartupBlend()
    assert b.feedback_scale(-1.0) == b.feedback_scale(0.0) == 0.65
    assert b.feedback_scale(0.5 * 4.5) == pytest.approx(0.65 + 0.35 * 0.5, abs=1e-15)  # smoothstep's middle
    assert b.feedback_scale(4.5) == b.feedback_scale(60.0) == 1.0
    grid = [b.feedback_scale(t) for t in np.linspace(0.0, 4.5, 101)]
    assert all(a <= c for a, c in zip(grid, grid[1:], strict=False))


def test_blend_default_settings_are_the_documented_ones():
    b = StartupBlend()
    assert (b.accel_max_m_s2, b.vertical_accel_max_m_s2, b.min_s, b.max_s) == (0.6, 1.0, 1.0, 8.0)
    assert (b.feedback_start, b.feedback_ramp_s) == (0.65, 4.5)
    g = LiftOffGate()
    assert (g.ramp_from, g.ramp_to, g.ramp_knee, g.ramp_slow, g.drift_max_m) == (0.5, 1.3, 0.9, 0.5, 0.3)
    assert (g.ground_tilt_max_deg, g.ground_vel_tau_s) == (3.0, 0.3)


def test_ground_ramp_slows_to_half_its_rate_above_the_knee():
    # 0.5 -> 1.3 hover thrusts at 0.4 /s (2 s for the whole ramp at one rate): the knee (0.9)
    # is reached at 1.0 s, then 0.2 /s, so 1.3 is reached at 3.0 s and held
    g = LiftOffGate(thrust_ramp_s=2.0)
    hover_n = 10.0
    for since_s, want in ((0.0, 0.5), (0.5, 0.7), (1.0, 0.9), (1.5, 1.0), (2.0, 1.1), (3.0, 1.3), (9.0, 1.3)):
        assert g.ramp_thrust_n(hover_n, since_s) == pytest.approx(want * hover_n, abs=1e-12), since_s
    straight = LiftOffGate(thrust_ramp_s=2.0, ramp_slow=1.0)
    assert straight.ramp_thrust_n(hover_n, 1.5) == pytest.approx(1.1 * hover_n, abs=1e-12)


@pytest.mark.parametrize("kw", [{"ramp_slow": 0.0}, {"ramp_slow": 1.5}, {"ramp_knee": 0.4}, {"ramp_knee": 1.4}])
def test_ground_ramp_refuses_a_knee_outside_the_ramp_or_a_bad_rate(kw):
    with pytest.raises(ValueError, match="ramp_"):
        LiftOffGate(thrust_ramp_s=2.0, **kw)


@pytest.mark.parametrize("kw", [{"ground_tilt_max_deg": -1.0}, {"ground_tilt_max_deg": 20.0},
                                {"ground_tilt_max_deg": float("nan")}, {"ground_vel_tau_s": 0.0},
                                {"ground_vel_tau_s": float("inf")}])
def test_ground_slide_damping_refuses_bad_settings(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        LiftOffGate(thrust_ramp_s=2.0, **kw)


def _step(startup=True, **gate):
    return ControlStep.for_vehicle("fxt", mass_kg=1.0, hover_thrust=0.49, gains={}, observer={},
                                   config=StepConfig(liftoff=LiftOffGate(thrust_ramp_s=2.0, **gate),
                                                     startup=StartupBlend() if startup else None),
                                   thrust_lag_s=0.05, loop={"thrust_lag": True})


def _state(t, z=0.0, x=0.0, vz=0.0, vx=0.0, vy=0.0):
    return VehicleState(t_s=t, pos_enu_m=(x, 0.0, z), vel_enu_m_s=(vx, vy, vz))


def test_ground_phase_is_level_ramped_and_keeps_the_observer_at_zero_whatever_the_error():
    """On the ground with a reference 1 m away and 1 m up, the step sends a level attitude and
    the ramp (0.5 -> 0.9 hover at 0.4 /s, then 0.2 /s), the observer estimate stays zero."""
    step = _step()
    ref = Reference(t_s=0.0, pos_enu_m=(1.0, 0.0, 1.0))
    step.reset(_state(0.0), ref, lifted_off=False)
    hover_n = 9.81
    for k in range(1, 100):
        t = 0.02 * k
        out = step.update(_state(t, z=0.1 * t), ref, lifted_off=False)  # a drifting estimate
        assert out.tilt_rad() == pytest.approx(0.0, abs=1e-12)
        u = 0.5 + 0.4 * t if t <= 1.0 else 0.9 + 0.2 * (t - 1.0)
        assert out.thrust_n == pytest.approx(hover_n * min(1.3, u), rel=1e-9)
        np.testing.assert_array_equal(out.diagnostics.dhat, 0.0)
        assert not out.lifted_off


@pytest.mark.parametrize("yaw_rad", [0.0, 1.1])
def test_ground_phase_leans_against_a_slide_only_past_the_knee_and_never_beyond_its_limit(yaw_rad):
    """Below the ramp's knee (0.9 hover, reached at 1.0 s) the ground holds the vehicle and the
    attitude stays level whatever the estimate's velocity; past it the thrust axis leans
    against the horizontal velocity, asking -v / 0.3 s, within 3 deg exactly (0.5 m/s sideways
    asks 1.67 m/s^2, over the 0.51 m/s^2 of 3 deg; 0.05 m/s asks 0.167 m/s^2: 0.97 deg)."""
    step = _step()
    ref = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), yaw_rad=yaw_rad)
    step.reset(_state(0.0), ref, lifted_off=False)
    for k in range(1, 50):  # 0.02-0.98 s: under the knee
        out = step.update(_state(0.02 * k, vx=0.3, vy=-0.4), ref, lifted_off=False)
        assert out.tilt_rad() == pytest.approx(0.0, abs=1e-12)
    for t, vx, vy, want_deg in ((1.2, 0.3, -0.4, 3.0), (1.3, -2.0, 0.0, 3.0),
                                (1.4, 0.05, 0.0, np.degrees(np.arctan(0.05 / 0.3 / 9.81)))):
        out = step.update(_state(t, vx=vx, vy=vy), ref, lifted_off=False)
        assert np.degrees(out.tilt_rad()) == pytest.approx(want_deg, abs=1e-9)
        up = np.array(frames.body_up_enu(out.q_wxyz))
        # the thrust leans against the velocity
        np.testing.assert_allclose(up[:2] / np.linalg.norm(up[:2]), -np.array([vx, vy]) / np.hypot(vx, vy),
                                   atol=1e-9)
        np.testing.assert_array_equal(out.diagnostics.dhat, 0.0)
    # off: level past the knee too
    level = _step(ground_tilt_max_deg=0.0)
    level.reset(_state(0.0), ref, lifted_off=False)
    out = level.update(_state(1.5, vx=0.5), ref, lifted_off=False)
    assert out.tilt_rad() == pytest.approx(0.0, abs=1e-12)


def test_liftoff_restarts_the_loop_from_the_state_it_finds():
    """At lift-off the controller starts afresh (observer estimate zero, adaptive gain at its
    start value), the reference it tracks starts at the measured state, and the small
    horizontal drift of the estimate on the ground is taken out."""
    step = _step()
    ref0 = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0))
    step.reset(_state(0.0), ref0, lifted_off=False)
    for k in range(1, 60):
        step.update(_state(0.02 * k, x=0.001 * k), ref0, lifted_off=False)
    st_lift = _state(1.2, z=0.06, x=0.06, vz=0.3)
    out = step.update(st_lift, Reference(t_s=1.2, pos_enu_m=(0.0, 0.0, 0.06)), lifted_off=True)
    assert out.lifted_off
    np.testing.assert_allclose(step.reference_offset_enu_m, [0.06, 0.0, 0.0], atol=1e-12)
    # the blended reference starts at the state: no position or velocity error at engagement
    np.testing.assert_allclose(out.diagnostics.e, 0.0, atol=1e-9)
    np.testing.assert_allclose(out.diagnostics.de, 0.0, atol=1e-9)
    np.testing.assert_allclose(out.diagnostics.dhat, 0.0, atol=1e-12)
    assert step.blend is not None


def _air_step(startup, gains=None):
    return ControlStep.for_vehicle("fxt", mass_kg=1.0, hover_thrust=0.49, gains=gains or {}, observer={},
                                   config=StepConfig(startup=startup), thrust_lag_s=0.05,
                                   loop={"thrust_lag": True})


def test_engaged_in_the_air_the_horizontal_feedback_starts_soft_and_ramps_to_the_gains():
    """Engaged in the air (a reset with the vehicle flying) the horizontal channels fly with
    their slopes at ``feedback_start`` of the gains': their command equals that of a step whose
    gains are scaled so (c1, c2, k1, k2 by the scale, eps divided by it) and the vertical
    command that of a step without the ramp; after ``feedback_ramp_s`` the scale is 1 and
    stays there, and a reset starts the ramp again. (A ramp of 10^6 s keeps the scale at its
    start, 0.65 to 1e-12, over the two ticks compared.)"""
    from offboard_fxt.control.tuning import flight_gains

    fg = flight_gains(0.05, 0.19, velocity_noise_m_s=0.02).gains
    f = 0.65
    scaled = {"c1": fg.c1 * f, "c2": fg.c2 * f, "b": fg.b, "delta": fg.delta, "k1": fg.k1 * f,
              "k2": fg.k2 * f, "br": fg.br, "k3": fg.k3, "eps": fg.eps / f}
    full = {k: getattr(fg, k) for k in scaled}
    soft = _air_step(StartupBlend(feedback_ramp_s=1e6), full)
    soft_all = _air_step(StartupBlend(feedback_start=1.0), scaled)
    stiff = _air_step(StartupBlend(feedback_start=1.0), full)
    ref = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0))
    start = VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0))
    for s in (soft, soft_all, stiff):
        s.reset(start, ref)
    # the vehicle then found 8 cm east, 6 cm low and moving: an error for every channel
    moved = VehicleState(t_s=0.02, pos_enu_m=(0.08, 0.0, 0.94), vel_enu_m_s=(0.1, -0.05, -0.1))
    a_soft, a_all, a_stiff = (s.update(moved, ref).diagnostics.u for s in (soft, soft_all, stiff))
    assert soft.horizontal_slope_scale == pytest.approx(f, abs=1e-12)
    np.testing.assert_allclose(a_soft[:2], a_all[:2], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a_soft[2], a_stiff[2], rtol=1e-9, atol=1e-12)
    assert abs(a_soft[0]) < abs(a_stiff[0])
    # the default ramp: 0.65 at the start, back to the gains after 4.5 s, again from a reset
    step = _air_step(StartupBlend(), full)
    step.reset(start, ref)
    step.update(VehicleState(t_s=0.02, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), ref)
    assert step.horizontal_slope_scale == pytest.approx(StartupBlend().feedback_scale(0.02), abs=1e-12)
    for k in range(2, 240):
        step.update(VehicleState(t_s=0.02 * k, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), ref)
    assert step.horizontal_slope_scale == 1.0
    step.reset(VehicleState(t_s=5.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), ref)
    assert step.horizontal_slope_scale == 0.65


def test_without_a_start_up_blend_or_with_a_controller_without_the_scale_the_gains_fly_as_given():
    step = _air_step(None)
    step.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    step.update(VehicleState(t_s=0.02, pos_enu_m=(0.1, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    assert step.horizontal_slope_scale == 1.0
    # a controller without the scale (PX4's cascaded PID) flies through the start-up
    pid = ControlStep.for_vehicle("pid", mass_kg=1.0, hover_thrust=0.49, gains={}, config=StepConfig(startup=StartupBlend()))
    pid.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    out = pid.update(VehicleState(t_s=0.02, pos_enu_m=(0.1, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    assert out.valid
    # a law without a linear slope (FT) flies its gains as given and says so
    ft = ControlStep.for_vehicle("ft", mass_kg=1.0, hover_thrust=0.49, gains={}, observer={},
                                 config=StepConfig(startup=StartupBlend()), thrust_lag_s=0.05,
                                 loop={"thrust_lag": True})
    ft.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    ft.update(VehicleState(t_s=0.02, pos_enu_m=(0.1, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    assert ft.horizontal_slope_scale == 1.0
    fxt = _air_step(StartupBlend())
    fxt.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), Reference(t_s=0.0, pos_enu_m=(0, 0, 1)))
    assert fxt.horizontal_slope_scale == 0.65


def test_an_offset_beyond_the_ground_drift_is_blended_not_absorbed():
    step = _step()
    ref0 = Reference(t_s=0.0, pos_enu_m=(1.0, 0.0, 0.0))
    step.reset(_state(0.0), ref0, lifted_off=False)
    step.update(_state(0.02), ref0, lifted_off=False)
    step.update(_state(0.04, z=0.05, vz=0.3), ref0, lifted_off=True)
    np.testing.assert_array_equal(step.reference_offset_enu_m, 0.0)
    np.testing.assert_allclose(step.blend.dpos_m, [-1.0, 0.0, 0.05], atol=1e-12)


def test_reference_clock_starts_at_the_start_at_time_on_liftoff():
    step = _step()
    step.reset(_state(5.0), Reference(t_s=5.0, pos_enu_m=(0, 0, 0)), lifted_off=False)
    assert step.reference_time_s(6.0, False, lambda: 0.7) == 0.0
    assert step.reference_time_s(6.5, True, lambda: 0.7) == pytest.approx(0.7)
    assert step.reference_time_s(7.5, True, lambda: 99.0) == pytest.approx(1.7), "latched once"


def test_takeoff_time_at_rise_inverts_the_takeoff_height():
    from offboard_fxt.mission.loader import load_mission

    m = load_mission("missions/paper_helix.yaml")
    traj = m.trajectory(0.0)
    z0 = float(traj.sample(0.0).pos_enu_m[2])
    for rise in (0.01, 0.06, 0.3):
        t = traj.time_at_rise(rise)
        assert float(traj.sample(t).pos_enu_m[2]) - z0 == pytest.approx(rise, abs=1e-9)
    assert traj.time_at_rise(0.0) == 0.0
    assert traj.time_at_rise(1e3) > 0.0


def _flight(airframe: str, offset_m: float, **kw):
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root / "scripts"))
    import bench_takeoff

    return bench_takeoff.fly(airframe, {0.0: "ground", 0.5: "0.5m", 1.0: "1m"}[offset_m], **kw)


@pytest.mark.parametrize("airframe", ["sih_quadx", "x500"])
def test_takeoff_from_the_ground_stays_within_3_deg_until_the_true_liftoff_and_gentle_after(airframe):
    """The shipped helix in process on the airframe's own vehicle file under case 1's
    sideways force: at most 3 deg of tilt before the plant's true lift-off (1e-9 deg: the
    limit's round trip through a quaternion), take-off peak error and overshoot under 0.10 m
    (the force the ground held slid the vehicle to 0.3-0.4 m/s before lift-off was proven
    when the ground phase stayed level: 0.108-0.117 m), no tick at the thrust ceiling after
    the first 0.2 s, the observer off its bounds in the start-up."""
    m = _flight(airframe, 0.0)
    assert m["ground_tilt_deg"] <= 3.0 + 1e-9
    assert m["takeoff_peak_m"] <= 0.10
    assert m["takeoff_overshoot_m"] <= 0.10
    assert m["ceiling_ticks_after_0_2s"] == 0
    assert not m["observer_at_bound"]
    # the decision comes after the true lift-off (2 cm), and before the ramp's thrust has
    # carried the vehicle 0.10 m up unled (the gate's 6 cm of estimated rise plus the
    # estimate's lag and drift). Not a time bound: the ramp slows past its knee, so the vehicle
    # leaves slowly and the time from 2 to 6 cm depends on the thrust it left at (under case 1's
    # upward force on sih_quadx, 0.33 s; the 0.3 s of the real take-offs' replay is checked in
    # tests/control/test_liftoff.py).
    assert m["t_true_lift_s"] <= m["t_liftoff_decision_s"]
    assert m["height_at_decision_m"] <= 0.10


def test_start_one_metre_off_the_reference_settles_without_windup_or_steep_tilt():
    """Engaged 1 m sideways from the reference (sih_quadx): tilt at most 15 deg, no tick at the
    thrust ceiling after 0.2 s, the observer off its bounds, inside 0.10 m within 3 s."""
    m = _flight("sih_quadx", 1.0)
    assert m["tilt_first_3s_deg"] <= 15.0
    assert m["ceiling_ticks_after_0_2s"] == 0
    assert not m["observer_at_bound"]
    assert m["settle_s"] <= 3.0


@pytest.mark.parametrize("seed", [1, 4])
def test_start_one_metre_off_on_an_ekf2_like_estimate_stays_within_15_deg(seed):
    """sih_quadx with EKF2's estimate error, calm air, engaged 1 m sideways: at most 15 deg in
    the first 3 s, settled within 3 s, tracking after take-off as before the soft start (within
    1 %). The two seeds are the steepest of seeds 1-6 (16.9 and 18.6 deg with the horizontal
    feedback at its full slopes from the start, 14.5 and 14.4 with the ramp)."""
    m = _flight("sih_quadx_ekf2", 1.0, disturbance="none", seed=seed)
    assert m["tilt_first_3s_deg"] <= 15.0
    assert m["settle_s"] <= 3.0
    assert m["ceiling_ticks_after_0_2s"] == 0
    assert not m["observer_at_bound"]
    assert m["rmse_after_takeoff_m"] <= 1.01 * {1: 0.0409, 4: 0.0345}[seed]


def test_the_take_off_bench_spreads_each_figure_over_the_seeds_and_skips_a_missing_one():
    """GIVEN two flights of one airframe and start (two plant seeds), one of which never
    touched the ground (its touchdown tilt NaN)
    THEN the bench's seed summary gives mean (min-max) of each figure over both, the touchdown
    tilt over the flight that has one, and a figure no flight has reads '-'."""
    import math
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
    import bench_takeoff

    base = {k: 1.0 for k, _, _ in bench_takeoff.SUMMARY_FIELDS}
    rows = [dict(base, airframe="sih_quadx", start="ground", hold_roll_std_deg=2.4, touchdown_tilt_deg=5.0,
                 settle_s=math.nan),
            dict(base, airframe="sih_quadx", start="ground", hold_roll_std_deg=3.2, touchdown_tilt_deg=math.nan,
                 settle_s=math.nan)]
    text = bench_takeoff._seed_summary(rows)
    assert "n=2" in text
    assert "hold roll 2.80 (2.40-3.20)" in text
    assert "td tilt 5.0 (5.0-5.0)" in text
    assert "settle -" in text


def test_the_take_off_bench_takes_the_lean_of_case_1_for_the_vehicle_that_cancels_it():
    """GIVEN case 1's sideways force (0.5 m/s^2 ENU along (sin t, cos t), 0.3 sin(t/2) + 0.2
    up) THEN the lean that cancels it is the thrust axis along (0, 0, g) - d: at t = 0, yaw 0 (the
    force north, the nose east) a roll of asin(0.5 / |(0, -0.5, g - 0.2)|) = 2.98 deg and no
    pitch; at t = pi/2 (the force east) a nose-down pitch of the same size over the lighter
    vertical; yawed 90 deg the two trade places; calm air leans nothing."""
    import math
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
    import bench_takeoff

    g = 9.81
    t = np.array([0.0, math.pi / 2])
    roll, pitch = bench_takeoff.disturbance_lean_rad(t, np.zeros(2), "case1", 1, g)
    dz = 0.3 * math.sin(math.pi / 4) + 0.2
    assert roll[0] == pytest.approx(math.asin(0.5 / math.hypot(0.5, g - 0.2)), abs=1e-4)
    assert pitch[0] == pytest.approx(0.0, abs=1e-4)
    assert roll[1] == pytest.approx(0.0, abs=1e-4)
    assert pitch[1] == pytest.approx(-math.atan2(0.5, g - dz), abs=1e-4)
    r90, p90 = bench_takeoff.disturbance_lean_rad(t[:1], np.array([math.pi / 2]), "case1", 1, g)
    assert p90[0] == pytest.approx(-roll[0], abs=1e-4) and r90[0] == pytest.approx(0.0, abs=1e-4)
    r0, p0 = bench_takeoff.disturbance_lean_rad(t, np.zeros(2), "none", 1, g)
    assert not r0.any() and not p0.any()


def test_the_hold_activity_less_the_disturbances_lean_is_below_the_whole_on_a_noise_free_vehicle():
    """x500 (its plant reports the truth) on the shipped helix under case 1: the holds' roll and
    pitch vary only with the lean that cancels the turning force and the loop's answer to it,
    so taking the lean out leaves less on both axes (measured 1.07 / 1.75 -> 0.89 / 0.85 deg),
    and still more than nothing (the loop's answer)."""
    m = _flight("x500", 0.0)
    assert m["hold_roll_std_beyond_lean_deg"] < m["hold_roll_std_deg"]
    assert m["hold_pitch_std_beyond_lean_deg"] < 0.7 * m["hold_pitch_std_deg"]
    assert m["hold_pitch_std_beyond_lean_deg"] > 0.1


def test_on_the_ground_the_estimates_rise_is_taken_out_of_the_error_whatever_the_horizontal_offset():
    """GIVEN a reference held 1 m sideways (beyond the 0.3 m of ground drift: a real offset) and
    an estimate that reads 0.13 m up while the vehicle stands (the plant's PX4 SIH-like estimate
    on seed 4) THEN the reference the error is reported against carries that height (within the
    0.3 m cap) and no horizontal shift, as it does for a reference straight above (before, the
    offset start reported the estimate's rise as a 0.13 m take-off overshoot on the ground)."""
    for x_ref, want_x in ((1.0, 0.0), (0.0, 0.02)):
        step = _step()
        ref0 = Reference(t_s=0.0, pos_enu_m=(x_ref, 0.0, 0.0))
        step.reset(_state(0.0), ref0, lifted_off=False)
        step.update(_state(0.02, x=0.02, z=0.13), ref0, lifted_off=False)
        np.testing.assert_allclose(step.reference_offset_enu_m, [want_x, 0.0, 0.13], atol=1e-12)
        step.update(_state(0.04, x=0.02, z=0.5), ref0, lifted_off=False)
        assert step.reference_offset_enu_m[2] == pytest.approx(0.3)


def test_liftoff_tilt_limit_defaults_and_shape():
    g = LiftOffGate()
    assert (g.liftoff_tilt_hold_s, g.liftoff_tilt_open_s) == (0.15, 0.3)
    full = np.radians(35.0)
    assert g.liftoff_tilt_limit_rad(0.0, full) == g.liftoff_tilt_limit_rad(0.15, full) == np.radians(3.0)
    assert g.liftoff_tilt_limit_rad(0.30, full) == pytest.approx(np.radians(3.0 + 32.0 * 0.5), abs=1e-12)
    assert g.liftoff_tilt_limit_rad(0.45, full) == full
    step_open = LiftOffGate(liftoff_tilt_hold_s=0.2, liftoff_tilt_open_s=0.0)  # held, then open at once
    assert step_open.liftoff_tilt_limit_rad(0.1, full) == np.radians(3.0)
    assert step_open.liftoff_tilt_limit_rad(0.2, full) == full


@pytest.mark.parametrize("kw", [{"liftoff_tilt_hold_s": -0.1}, {"liftoff_tilt_open_s": float("nan")},
                                {"liftoff_tilt_open_s": float("inf")}])
def test_liftoff_tilt_limit_refuses_a_time_that_is_not_one(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        LiftOffGate(thrust_ramp_s=2.0, **kw)


def test_after_liftoff_the_tilt_stays_within_the_ground_limit_then_opens_in_the_same_direction():
    """Lifted off, the estimate then reads 0.5 m/s eastward: the loop asks for more than 5 deg
    at once; for 0.15 s the tilt is 3 deg exactly, leaning the way the unlimited command leans
    (a step with the limit off, fed the same states); then its limit opens linearly (3 deg +
    32 deg per 0.3 s at 35 deg) and is gone from 0.45 s."""
    step = _step()
    free = _step(liftoff_tilt_hold_s=0.0, liftoff_tilt_open_s=0.0)
    ref0 = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0))
    for s in (step, free):
        s.reset(_state(0.0), ref0, lifted_off=False)
        s.update(_state(0.02), ref0, lifted_off=False)
    ref = Reference(t_s=0.04, pos_enu_m=(0.0, 0.0, 0.05))
    for k in range(2, 40):
        t = 0.02 * k
        st = _state(t, z=0.05, vx=0.5 if k > 2 else 0.0, vz=0.2)
        out = step.update(st, ref, lifted_off=True)
        out_free = free.update(st, ref, lifted_off=True)
        since = t - 0.04
        tilt, tilt_free = out.tilt_rad(), out_free.tilt_rad()
        cap = LiftOffGate().liftoff_tilt_limit_rad(since, np.radians(35.0))
        assert tilt <= cap + 1e-9
        held = step.liftoff_tilt_limit_rad
        assert (held is None) if cap >= np.radians(35.0) else held == pytest.approx(cap, abs=1e-12)
        if tilt_free > cap + 1e-6:
            assert tilt == pytest.approx(cap, abs=1e-9)
            up, up_free = np.array(frames.body_up_enu(out.q_wxyz)), np.array(frames.body_up_enu(out_free.q_wxyz))
            np.testing.assert_allclose(up[:2] / np.linalg.norm(up[:2]), up_free[:2] / np.linalg.norm(up_free[:2]),
                                       atol=1e-9)
        if k == 5:
            assert np.degrees(tilt_free) > 5.0 and np.degrees(tilt) == pytest.approx(3.0, abs=1e-9)
    assert step.liftoff_tilt_limit_rad is None, "the limit is gone once it has opened"


class _UserController:
    """A user's own controller around the FxT law: the protocol's members and a one-argument
    ``note_applied``, no ``restart``, no slope scale, no adaptation gate."""

    name = "user"

    def __init__(self, inner):
        self._inner = inner
        self.mass_kg, self.g_m_s2 = inner.mass_kg, inner.g_m_s2
        self.noted: list[float] = []
        self.resets = 0

    def reset(self, state, ref):
        self.resets += 1
        self._inner.reset(state, ref)

    def update(self, t_s, state, ref):
        return self._inner.update(t_s, state, ref)

    @property
    def diagnostics(self):
        return self._inner.diagnostics

    def note_applied(self, thrust_n):
        self.noted.append(thrust_n)


def test_a_users_controller_with_only_the_protocol_and_a_one_argument_note_flies_the_gate_and_the_limit():
    """Through the ground ramp, the lift-off (a reset: it has no restart) and the lift-off tilt
    limit, the step calls a one-argument ``note_applied`` with the thrust alone, never the axis,
    and the limit holds its 3 deg; the start-up ramp has nothing to scale (1)."""
    user = _UserController(_step().controller)
    step = ControlStep(user, _step().thrust, StepConfig(liftoff=LiftOffGate(thrust_ramp_s=2.0), startup=StartupBlend()))
    assert isinstance(user, PositionController)
    ref0 = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0))
    step.reset(_state(0.0), ref0, lifted_off=False)
    out = step.update(_state(0.02), ref0, lifted_off=False)
    assert user.noted == [out.thrust_n], "the ground ramp's thrust"
    resets = user.resets
    ref = Reference(t_s=0.04, pos_enu_m=(0.0, 0.0, 0.05))
    for k in range(2, 8):
        out = step.update(_state(0.02 * k, z=0.05, vx=0.5 if k > 2 else 0.0, vz=0.2), ref, lifted_off=True)
        assert np.degrees(out.tilt_rad()) <= 3.0 + 1e-9
    assert user.resets == resets + 1, "lifted off: a reset in place of the restart it lacks"
    assert len(user.noted) > 1 and all(isinstance(n, float) for n in user.noted)
    assert step.horizontal_slope_scale == 1.0


def test_an_engagement_in_the_air_has_no_liftoff_tilt_limit():
    step = _step()
    step.reset(_state(0.0, z=1.0), Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0)), lifted_off=True)
    out = step.update(_state(0.02, z=1.0, vx=0.5), Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0)))
    assert np.degrees(out.tilt_rad()) > 3.0


def test_the_liftoff_tilt_limit_keeps_the_vertical_force_and_tells_the_controller_what_it_sent():
    """A 20 deg command 0.05 s after the lift-off decision leaves at 3 deg, leaning the same way,
    with the thrust whose vertical part is the command's (as eq (3)'s total-tilt guard does:
    the command's vertical force, not its magnitude), no body-rate feed-forward, and the
    controller's last thrust and thrust axis are the ones sent."""
    from offboard_fxt.types import AttitudeThrustCommand

    step = _step()
    step.reset(_state(0.0), Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0)), lifted_off=False)
    step.update(_state(0.02), Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0)), lifted_off=False)
    step.update(_state(0.04, z=0.05, vz=0.2), Reference(t_s=0.04, pos_enu_m=(0.0, 0.0, 0.05)), lifted_off=True)
    q = frames.euler_zyx_to_quat(np.radians(-12.0), np.radians(16.0), 0.4)
    cmd = AttitudeThrustCommand(t_s=0.09, q_wxyz=q, thrust_n=11.0, body_rate_flu_rad_s=np.array([0.3, -0.2, 0.0]))
    out = step._liftoff_tilt(cmd, 0.09, 0.4)
    z_in, z_out = np.array(frames.body_up_enu(q)), np.array(frames.body_up_enu(out.q_wxyz))
    assert np.degrees(np.arccos(z_out[2])) == pytest.approx(3.0, abs=1e-9)
    np.testing.assert_allclose(z_out[:2] / np.linalg.norm(z_out[:2]), z_in[:2] / np.linalg.norm(z_in[:2]), atol=1e-12)
    assert out.thrust_n * z_out[2] == pytest.approx(cmd.thrust_n * z_in[2], rel=1e-12)
    np.testing.assert_array_equal(out.body_rate_flu_rad_s, 0.0)
    c = step.controller
    assert c._thrust_prev_n == out.thrust_n
    np.testing.assert_allclose(c._zc_prev, z_out, atol=1e-12)


def test_the_tilt_rate_limit_holds_while_the_liftoff_tilt_limit_opens():
    """With a tilt-rate limit of 60 deg/s in the loop, the command's tilt changes by at most
    60 deg/s x 20 ms per tick through the lift-off limit's hold and opening (the controller
    is told the limited axis, so it rates from what was sent, not from its own 35 deg)."""
    step = ControlStep.for_vehicle("fxt", mass_kg=1.0, hover_thrust=0.49, gains={}, observer={},
                                   config=StepConfig(liftoff=LiftOffGate(thrust_ramp_s=2.0), startup=StartupBlend()),
                                   thrust_lag_s=0.05, loop={"thrust_lag": True, "tilt_rate_max_deg_s": 60.0})
    ref = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0))
    step.reset(_state(0.0), ref, lifted_off=False)
    step.update(_state(0.02), ref, lifted_off=False)
    tilts = []
    for k in range(2, 40):
        out = step.update(_state(0.02 * k, z=0.05, vx=3.0 if k > 2 else 0.0, vz=0.2),
                          Reference(t_s=0.04, pos_enu_m=(0.0, 0.0, 0.05)), lifted_off=True)
        tilts.append(np.degrees(out.tilt_rad()))
    steps = np.abs(np.diff(tilts))
    assert max(tilts) > 10.0, "the law leans hard: the limits are what holds it"
    assert steps.max() <= 60.0 * 0.02 + 1e-6, steps.max()


# ------------------------------------------------------------------ the landing's last metre
def test_landing_approach_defaults_and_shape():
    """Half the slopes at the landing height and below, the gains from 0.7 m up, a smoothstep
    between (0.75 half way); a height that is not a number leaves the gains; the noise from
    which auto turns it on is 0.01 m/s."""
    from offboard_fxt.control.step import LANDING_NOISE_MIN_M_S, LandingApproach

    la = LandingApproach()
    assert (la.height_m, la.feedback_end, LANDING_NOISE_MIN_M_S) == (0.7, 0.5, 0.01)
    assert (la.tilt_height_m, la.tilt_margin_deg) == (0.4, 1.0)
    assert LandingApproach(tilt_margin_deg=0.0).tilt_margin_deg == 0.0
    assert la.feedback_scale(0.7) == la.feedback_scale(3.0) == 1.0
    assert la.feedback_scale(0.0) == la.feedback_scale(-0.7) == 0.5
    assert la.feedback_scale(0.35) == pytest.approx(0.75, abs=1e-12)
    assert la.feedback_scale(float("nan")) == 1.0
    heights = np.linspace(-0.5, 1.5, 201)
    assert np.all(np.diff([la.feedback_scale(h) for h in heights]) >= 0.0), "softer the lower"


def test_landing_tilt_limit_is_the_disturbances_lean_plus_the_margin_from_its_height_down():
    """None above 0.4 m; at 0.4 m and below (the ground search too) the lean eq (3) gives a
    vehicle at rest under the estimate with the tilt decoupling's vertical,
    atan(|dhat_xy| / max(g - dhat_z, g)), plus 1 deg: a push down steepens it, a push up (the
    ground's, at the contact) does not widen it; None for an estimate or a height that is not a
    number, and without a margin."""
    from offboard_fxt.control.step import LandingApproach

    la = LandingApproach()
    one = np.radians(1.0)
    assert la.tilt_limit_rad(0.41, (0.3, -0.4, -0.2), 9.81) is None
    for h in (0.4, 0.0, -0.6):
        assert la.tilt_limit_rad(h, (0.3, -0.4, -0.2), 9.81) == pytest.approx(np.arctan2(0.5, 10.01) + one, abs=1e-15)
    assert la.tilt_limit_rad(0.2, (0.3, -0.4, 3.0), 9.81) == pytest.approx(np.arctan2(0.5, 9.81) + one, abs=1e-15)
    assert la.tilt_limit_rad(0.2, (0.0, 0.0, 0.0), 9.81) == pytest.approx(one, abs=1e-15)
    assert la.tilt_limit_rad(float("nan"), (0.3, -0.4, 0.0), 9.81) is None
    assert la.tilt_limit_rad(0.2, (float("nan"), 0.0, 0.0), 9.81) is None
    assert LandingApproach(tilt_margin_deg=None).tilt_limit_rad(0.0, (0.3, -0.4, 0.0), 9.81) is None


@pytest.mark.parametrize("kw", [{"height_m": 0.0}, {"height_m": float("inf")}, {"feedback_end": 0.0},
                                {"feedback_end": 1.5}, {"feedback_end": float("nan")},
                                {"tilt_height_m": -0.1}, {"tilt_height_m": 0.8}, {"tilt_height_m": float("nan")},
                                {"tilt_margin_deg": -1.0}, {"tilt_margin_deg": 16.0},
                                {"tilt_margin_deg": float("inf")}])
def test_landing_approach_refuses_bad_settings(kw):
    from offboard_fxt.control.step import LandingApproach

    with pytest.raises(ValueError, match=next(iter(kw))):
        LandingApproach(**kw)


@pytest.mark.parametrize(("approach", "gate", "noise", "on"), [
    ("auto", True, 0.021, True), ("auto", True, 0.01, True), ("auto", True, 0.0005, False),
    ("auto", True, None, False), ("auto", False, 0.05, False), ("always", False, None, True),
    ("never", True, 0.05, False)])
def test_landing_approach_auto_follows_the_gate_and_the_vehicles_stated_velocity_noise(approach, gate, noise, on):
    """auto: with the lift-off gate (the first and last seconds) on a vehicle stating 0.01 m/s
    or more; a loop without the gate, the paper's ideal one included, stays as it was."""
    from offboard_fxt.control.step import LandingApproach
    from offboard_fxt.control.vehicle import loop_config

    loop = loop_config({"takeoff_gate": gate, "landing_approach": approach})
    assert loop.step_config(velocity_noise_m_s=noise).landing == (LandingApproach() if on else None)
    assert loop_config(None).step_config(velocity_noise_m_s=0.05).landing is None
    assert loop_config(None).ideal and not loop_config({"landing_approach": "always"}).ideal


def test_in_a_landing_the_step_softens_the_horizontal_feedback_and_restores_it_after():
    """Fed the landing's height, the step flies the horizontal slopes at the approach's scale
    (0.5 at the landing height, 0.75 0.35 m up); without it (another segment) the gains are
    back on the next update; a step without the approach ignores the height."""
    from offboard_fxt.control.step import LandingApproach

    soft = _air_step(None)
    soft = ControlStep(soft.controller, soft.thrust, StepConfig(landing=LandingApproach()))
    plain = _air_step(None)
    ref = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0))
    for s in (soft, plain):
        s.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), ref)
    st = [VehicleState(t_s=0.02 * k, pos_enu_m=(0.05, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)) for k in range(1, 5)]
    a_soft = soft.update(st[0], ref, landing_height_m=0.0).diagnostics.u
    a_plain = plain.update(st[0], ref, landing_height_m=0.0).diagnostics.u
    assert soft.horizontal_slope_scale == 0.5 and plain.horizontal_slope_scale == 1.0
    assert abs(a_soft[0]) < abs(a_plain[0])
    soft.update(st[1], ref, landing_height_m=0.35)
    assert soft.horizontal_slope_scale == pytest.approx(0.75, abs=1e-12)
    soft.update(st[2], ref)
    assert soft.horizontal_slope_scale == 1.0


def _landing_step(margin=1.0, observer=True):
    from offboard_fxt.control.step import LandingApproach

    base = _air_step(None)
    step = ControlStep(base.controller, base.thrust, StepConfig(landing=LandingApproach(tilt_margin_deg=margin)))
    if not observer:
        step.controller.observer = None
    ref = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0))
    step.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), ref)
    return step, ref


def test_in_the_landings_last_decimetres_the_tilt_stays_within_the_lean_and_the_margin():
    """Half a metre off sideways at the landing height (the estimate calm: the lean 0) the
    command leaves at 1 deg, leaning the same way, with the
    command's vertical force, and the controller is told what was sent; 0.5 m up (above the
    limit's 0.4 m) it is not limited, nor is a controller without an observer (no estimate of
    the lean); a reset forgets the limit."""
    st = VehicleState(t_s=0.02, pos_enu_m=(0.3, 0.4, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0))
    free, ref = _landing_step(margin=None)  # the same softened feedback, no limit: what the law asks
    raw = free.update(st, ref, landing_height_m=0.0).command
    step, ref = _landing_step()
    out = step.update(st, ref, landing_height_m=0.0)
    z_raw, z_out = np.array(frames.body_up_enu(raw.q_wxyz)), np.array(frames.body_up_enu(out.q_wxyz))
    assert np.degrees(np.arccos(z_raw[2])) > 3.0, "the law leans: the limit is what holds it"
    assert np.degrees(out.tilt_rad()) == pytest.approx(1.0, abs=1e-9)
    assert step.landing_tilt_limit_rad == pytest.approx(np.radians(1.0), abs=1e-12)
    np.testing.assert_allclose(z_out[:2] / np.linalg.norm(z_out[:2]), z_raw[:2] / np.linalg.norm(z_raw[:2]), atol=1e-9)
    assert out.command.thrust_n * z_out[2] == pytest.approx(raw.thrust_n * z_raw[2], rel=1e-9)
    assert step.controller._thrust_prev_n == out.command.thrust_n
    np.testing.assert_allclose(step.controller._zc_prev, z_out, atol=1e-12)
    step.reset(VehicleState(t_s=0.04, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)), ref)
    assert step.landing_tilt_limit_rad is None
    step, ref = _landing_step()
    out = step.update(st, ref, landing_height_m=0.5)
    assert np.degrees(out.tilt_rad()) > 3.0 and step.landing_tilt_limit_rad is None
    step, ref = _landing_step(observer=False)
    out = step.update(st, ref, landing_height_m=0.0)
    assert np.degrees(out.tilt_rad()) > 3.0 and step.landing_tilt_limit_rad is None


@pytest.mark.parametrize("deg", [5.0, -5.0, 3.5, -3.5])
def test_under_a_steady_force_the_landing_limit_lets_the_lean_through_and_caps_the_tilt(deg):
    """With the observer reading 0.5 m/s^2 towards +x (the lean: 2.92 deg towards -x, the limit
    3.92 deg) a command at the lean is left as it is; one tilted ``deg`` along x, towards the
    lean or against it, leaves at 3.92 deg in its own direction (a tilt limit, not a cone about
    the lean: the feedback may still correct against the lean within it), with the command's
    vertical force; 3.5 deg is within the limit and is left as it is."""
    from offboard_fxt.control.base import Diagnostics
    from offboard_fxt.types import AttitudeThrustCommand

    step, _ = _landing_step()
    step.controller._diag = Diagnostics(dhat_enu_m_s2=np.array([0.5, 0.0, 0.0]))
    lean = np.arctan2(0.5, 9.81)
    cap = lean + np.radians(1.0)
    at_lean = AttitudeThrustCommand(t_s=0.0, q_wxyz=frames.euler_zyx_to_quat(0.0, -lean, 0.0), thrust_n=9.9)
    assert step._landing_tilt(at_lean, 0.0, 0.0) is at_lean
    assert step.landing_tilt_limit_rad == pytest.approx(cap, abs=1e-15)
    q = frames.euler_zyx_to_quat(0.0, np.radians(deg), 0.0)  # pitch: the axis leans along x
    cmd = AttitudeThrustCommand(t_s=0.0, q_wxyz=q, thrust_n=9.9)
    out = step._landing_tilt(cmd, 0.0, 0.0)
    if abs(deg) < np.degrees(cap):
        assert out is cmd
        return
    z_in, z_out = np.array(frames.body_up_enu(q)), np.array(frames.body_up_enu(out.q_wxyz))
    assert np.arccos(z_out[2]) == pytest.approx(cap, abs=1e-12)
    assert np.sign(z_out[0]) == np.sign(z_in[0]) and abs(z_out[1]) < 1e-12
    assert out.thrust_n * z_out[2] == pytest.approx(cmd.thrust_n * z_in[2], rel=1e-12)


@pytest.mark.parametrize("seed", [1, 2])
def test_on_an_ekf2_like_estimate_the_feet_meet_the_ground_within_4_5_deg_in_calm_air(seed):
    """The shipped helix in process on sih_quadx_ekf2 (EKF2's estimate error: a random walk the
    loop takes for motion), calm air: from the true contact on, the larger of the vehicle's
    tilt and the setpoint's in force. Without the landing's tilt limit seeds 1 and 2 met the
    ground at 7.2 and 5.7 deg (the command chasing the estimate in the last half second); with
    it 4.1 and 3.3 (4.1 the steepest of seeds 1-6 with it; the bound leaves 0.4 deg for the
    arithmetic of another machine, far below both figures without it)."""
    m = _flight("sih_quadx_ekf2", 0.0, disturbance="none", seed=seed)
    assert m["touchdown_tilt_deg"] <= 4.5


@pytest.mark.parametrize("seed", [1, 2])
def test_on_a_noisy_estimate_the_feet_meet_the_ground_within_3_deg_in_calm_air(seed):
    """The shipped helix in process on sih_quadx (its reporting model's white noise), calm air:
    from the true contact on, the larger of the vehicle's tilt and the setpoint's in force stays
    within 3 deg. The seeds are the two steepest of seeds 1-4 with the gains all the way down
    (3.7 and 3.4 deg; 2.5 and 2.7 with the landing's soft last 0.7 m)."""
    m = _flight("sih_quadx", 0.0, disturbance="none", seed=seed)
    assert m["touchdown_tilt_deg"] <= 3.0


def test_the_landing_softens_as_far_as_the_start_up_ramp_and_no_further_and_ends_with_the_landing():
    """Both at once (a landing inside the 4.5 s soft start): the softer of the two; once the
    ramp has ended inside the landing the landing's scale holds, and leaving the landing (no
    height) gives the gains back on the next update."""
    from offboard_fxt.control.step import LandingApproach

    base = _air_step(None)
    step = ControlStep(base.controller, base.thrust, StepConfig(startup=StartupBlend(), landing=LandingApproach()))
    ref = Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0))
    st = lambda t: VehicleState(t_s=t, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0))  # noqa: E731
    step.reset(st(0.0), ref)
    step.update(st(0.02), ref, landing_height_m=0.5)  # ramp 0.65, landing 0.5 + 0.5 x 0.35
    assert step.horizontal_slope_scale == pytest.approx(StartupBlend().feedback_scale(0.02), abs=1e-12)
    step.update(st(0.04), ref, landing_height_m=0.0)  # landing 0.5 < ramp
    assert step.horizontal_slope_scale == 0.5
    step.update(st(6.0), ref, landing_height_m=0.35)  # the ramp is over: the landing alone
    assert step.horizontal_slope_scale == pytest.approx(0.75, abs=1e-12)
    step.update(st(6.02), ref)
    assert step.horizontal_slope_scale == 1.0


class _Forwarding:
    """A wrapper that forwards every attribute to the controller inside (``__getattr__``)."""

    def __init__(self, inner):
        self._inner = inner

    def __getattr__(self, name):
        return getattr(self._inner, name)


def test_a_controller_forwarding_its_attributes_gets_the_soft_start_and_a_keyword_axis_is_passed_by_name():
    base = _air_step(None)
    wrapped = ControlStep(_Forwarding(base.controller), base.thrust, StepConfig(startup=StartupBlend()))
    wrapped.reset(VehicleState(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0), vel_enu_m_s=(0.0, 0.0, 0.0)),
                  Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 1.0)))
    assert wrapped.horizontal_slope_scale == 0.65

    class KeywordAxis(_UserController):
        def note_applied(self, thrust_n, *, axis=None):
            self.noted.append((thrust_n, axis))

    user = KeywordAxis(_step().controller)
    step = ControlStep(user, _step().thrust, StepConfig(liftoff=LiftOffGate(thrust_ramp_s=2.0)))
    step.reset(_state(0.0), Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0)), lifted_off=False)
    step.update(_state(0.02), Reference(t_s=0.0, pos_enu_m=(0.0, 0.0, 0.0)), lifted_off=False)
    ref = Reference(t_s=0.04, pos_enu_m=(0.0, 0.0, 0.05))
    for k in range(2, 6):
        step.update(_state(0.02 * k, z=0.05, vx=0.5 if k > 2 else 0.0, vz=0.2), ref, lifted_off=True)
    assert any(axis is not None and len(axis) == 3 for _, axis in user.noted[1:]), user.noted
