"""ControlStep.for_vehicle speaks the vehicle files' vocabulary, derives the recommended set-up from
the vehicle's data, takes its limits from the vehicle and refuses what a controller cannot use."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import offboard_fxt
from offboard_fxt import (
    ControlStep,
    NewtonThrust,
    Reference,
    ThrustModel,
    VehicleState,
    flight_gains,
)
from offboard_fxt.control.config import LoopOptions
from offboard_fxt.control.thrust import DEFAULT_FLOOR_HOVERS, vehicle_thrust
from offboard_fxt.control.vehicle import RECOMMENDED_LOOP, loop_config, recommended_loop

SIH = dict(mass_kg=1.0, g_m_s2=9.81, hover_thrust=0.4905, thrust_lag_s=0.05, attitude_tau_s=0.175,
           velocity_noise_m_s=0.021)


def test_public_names_the_readme_uses_are_exported_at_the_top_level():
    for name in ("ControlStep", "LoopOptions", "LiftOffGate", "flight_gains", "FlightGains",
                 "ThrustModel", "NewtonThrust", "StepConfig", "StepOutput", "StepDiagnostics",
                 "ObserverParams", "Reference", "VehicleState"):
        assert name in offboard_fxt.__all__
        assert getattr(offboard_fxt, name) is not None


def test_defaults_are_the_gain_rule_and_the_vehicle_files_loop_for_the_vehicles_data():
    """GIVEN the SIH quad's data WHEN for_vehicle runs with no gains/observer/loop THEN the gains
    and observer are flight_gains of its lag, attitude constant and noise (the delay compensated by
    the prediction), and the loop is the vehicle files' with the vehicle's lag and attitude tau."""
    step = ControlStep.for_vehicle("fxt", **SIH, delay_s=0.02)
    fg = flight_gains(0.05, 0.175, delay_s=0.02, predicted=True, velocity_noise_m_s=0.021)
    assert step.controller.gains == fg.gains
    assert step.controller.observer.params == fg.observer
    loop = step.controller.loop
    assert (loop.thrust_lag_s, loop.attitude_tau_s, loop.predict, loop.velocity,
            loop.feedforward_lead, loop.tilt_decouple) == (0.05, 0.175, True, "fused", True, True)
    assert step.config.liftoff is not None  # takeoff_gate: true, as the vehicle files have it
    assert dict(RECOMMENDED_LOOP) == {"thrust_lag": True, "predict": True, "takeoff_gate": True,
                                      "velocity": "fused", "feedforward_lead": True,
                                      "tilt_decouple": True}


def test_an_exact_state_is_used_as_is_by_the_auto_loop():
    """velocity_noise_m_s 0 (a simulator's own state): the auto loop reads the velocity raw; not
    stated, or an estimator's noise: fused, as the vehicle files fly."""
    exact = ControlStep.for_vehicle("fxt", mass_kg=1.0, thrust_max_n=20.0, velocity_noise_m_s=0.0)
    assert exact.controller.loop.velocity == "raw"
    for noise in (None, 0.021):
        step = ControlStep.for_vehicle("fxt", mass_kg=1.0, thrust_max_n=20.0,
                                       velocity_noise_m_s=noise)
        assert step.controller.loop.velocity == "fused"
    assert recommended_loop(0.0) == dict(RECOMMENDED_LOOP, velocity="raw")


def test_explicit_auto_and_a_vehicle_files_loop_mapping_are_accepted():
    step = ControlStep.for_vehicle("fxt", **SIH, gains="auto", observer="auto",
                                   loop={"thrust_lag": True, "predict": True, "takeoff_gate": True})
    assert step.controller.loop.thrust_lag_s == 0.05
    assert step.controller.loop.attitude_tau_s == 0.175
    assert step.predicts


def test_a_loop_options_object_gets_the_vehicles_attitude_time_constant_when_it_uses_one():
    step = ControlStep.for_vehicle("fxt", **SIH, loop=LoopOptions(predict=True, thrust_lag_s=0.03))
    assert step.controller.loop.attitude_tau_s == 0.175
    assert step.controller.loop.thrust_lag_s == 0.03


def test_the_delay_means_the_same_in_flight_gains_with_and_without_prediction():
    """delay_s is the loop delay: with prediction the rule leaves no room for it, without it adds
    to the inner lag (tau_eff = attitude + lag + delay)."""
    a = flight_gains(0.05, 0.175, delay_s=0.03, predicted=True)
    b = flight_gains(0.05, 0.175, delay_s=0.03)
    assert a.tau_eff_s == pytest.approx(0.225) and b.tau_eff_s == pytest.approx(0.255)
    assert a == flight_gains(0.05, 0.175)
    step = ControlStep.for_vehicle("fxt", **SIH, delay_s=0.03, loop={"thrust_lag": True})
    assert step.controller.gains == b.gains


@pytest.mark.parametrize(("kwargs", "field"), [
    (dict(loop={"thrust_lag_s": 0.05}), "loop.thrust_lag_s"),
    (dict(loop={"attitude_tau_s": 0.1}), "loop.attitude_tau_s"),
    (dict(loop={"thrust_lagg": True}), "loop.thrust_lagg"),
    (dict(loop={"predict": "yes"}), "loop.predict"),
    (dict(loop="fast"), "loop"),
    (dict(gains="fast"), "gains"),
    (dict(gains={"k9": 1.0}), "k9"),
    (dict(observer={"eps_o": -1.0}), "eps_o"),
    (dict(attitude_tau_s=0.0), "attitude_tau_s"),
    (dict(delay_s=-0.01), "delay_s"),
    (dict(thr_min=0.1, thrust_min_n=1.0), "thr_min"),
])
def test_bad_fields_are_one_clear_error_naming_the_field(kwargs, field):
    data = dict(SIH)
    data.update({k: v for k, v in kwargs.items() if k in data})
    other = {k: v for k, v in kwargs.items() if k not in data}
    with pytest.raises(ValueError) as exc:
        ControlStep.for_vehicle("fxt", **data, **other)
    assert str(exc.value).startswith(field + ":"), str(exc.value)
    assert "\n" not in str(exc.value)


def test_a_unitless_field_out_of_range_says_its_range_without_an_empty_unit():
    """hover_thrust has no unit: its message ends at the range (before: ``... < 1 []``); a field
    with one names it."""
    data = dict(SIH, hover_thrust=1.2)
    with pytest.raises(ValueError) as exc:
        ControlStep.for_vehicle("fxt", **data)
    assert str(exc.value) == "hover_thrust: 1.2 is out of range, expected 0 < value < 1"
    with pytest.raises(ValueError, match=r"mass_kg: -1\.0 is out of range, expected .* \[kg\]$"):
        ControlStep.for_vehicle("fxt", **dict(SIH, mass_kg=-1.0))


@pytest.mark.parametrize(("controller", "kwargs", "field"), [
    ("pid", dict(loop={"predict": True}), "loop"),
    ("pid", dict(loop="auto"), "loop"),
    ("geometric", dict(loop={"velocity": "fused"}), "loop"),
    ("pid", dict(gains="auto"), "gains"),
    ("smc", dict(gains="auto"), "gains"),
    ("pid", dict(observer="auto"), "observer"),
    ("pid", dict(observer={"tp_s": 1.0}), "observer"),
    ("pid", dict(gains={"thr_hover": 0.5}), "thr_hover"),
    ("pid", dict(gains={"MPC_THR_HOVER": 0.5}), "MPC_THR_HOVER"),
])
def test_options_a_controller_cannot_use_are_refused(controller, kwargs, field):
    with pytest.raises(ValueError) as exc:
        ControlStep.for_vehicle(controller, **SIH, **kwargs)
    assert str(exc.value).startswith(field + ":"), str(exc.value)


def test_the_take_off_gate_given_twice_is_refused():
    from offboard_fxt import LiftOffGate, StepConfig

    with pytest.raises(ValueError, match="^loop.takeoff_gate:"):
        ControlStep.for_vehicle("fxt", **SIH, config=StepConfig(liftoff=LiftOffGate()))


def test_loop_steps_options_apply_to_every_controller():
    step = ControlStep.for_vehicle("pid", **SIH, loop={"takeoff_gate": True, "setpoint_delay_s": 0.01})
    assert step.config.liftoff is not None and step.config.transport_delay_s == 0.01


def test_pid_flies_with_the_vehicles_hover_thrust_and_thrust_range():
    """GIVEN a 27 g quad hovering at 0.066 (outside PX4's 0.1-0.8) WHEN pid is built THEN its
    hover thrust, floor and ceiling are the thrust model's, so 1 g of demand is 1 g of thrust."""
    step = ControlStep.for_vehicle("pid", mass_kg=0.027, hover_thrust=0.066, max_tilt_deg=35.0)
    g = step.controller.gains
    assert g.thr_hover == 0.066
    assert g.thr_min == pytest.approx(DEFAULT_FLOOR_HOVERS * 0.066)
    assert g.thr_max == 1.0
    assert step.controller.thrust_max_n == pytest.approx(step.thrust.thrust_max_n)
    st_ = VehicleState(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    out = step.update(st_, Reference(0.0, (0.0, 0.0, 1.0)))
    assert out.thrust_norm == pytest.approx(0.066, rel=1e-6)
    assert out.thrust_n == pytest.approx(0.027 * 9.81, rel=1e-6)


def test_newton_mode_needs_no_hover_thrust_and_clamps_to_the_vehicles_limits_exactly():
    """GIVEN a plant that takes newtons (20 N ceiling, 1 kg) WHEN the step is asked for far too
    much and far too little THEN it sends exactly the ceiling and the floor (0.2 of the weight),
    and the controller's own guards are the same numbers."""
    step = ControlStep.for_vehicle("fxt", mass_kg=1.0, thrust_max_n=20.0, thrust_lag_s=0.05,
                                   attitude_tau_s=0.09, loop={})
    assert isinstance(step.thrust, NewtonThrust)
    assert step.thrust.thrust_min_n == pytest.approx(0.2 * 9.81)
    lim = step.controller.limits
    assert lim.thrust_max_n == pytest.approx(20.0) and lim.thrust_min_n == pytest.approx(1.962)
    state = VehicleState(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    up = step.update(state, Reference(0.0, (0.0, 0.0, 30.0)))
    assert up.thrust_n == pytest.approx(20.0) and up.thrust_norm == pytest.approx(1.0)
    step.reset(state, Reference(0.0, (0.0, 0.0, -30.0)))
    down = step.update(state, Reference(0.0, (0.0, 0.0, -30.0)))
    assert down.thrust_n == pytest.approx(1.962)


def test_newton_mode_refuses_a_normalized_floor_and_needs_a_ceiling():
    with pytest.raises(ValueError, match="^thr_min:"):
        ControlStep.for_vehicle("fxt", mass_kg=1.0, thrust_max_n=20.0, thr_min=0.1)
    with pytest.raises(ValueError, match="^thrust_max_n:"):
        ControlStep.for_vehicle("fxt", mass_kg=1.0)


def test_the_floor_is_relative_to_the_vehicle_not_pxs_absolute_value():
    """A light quad hovering at 0.13: the floor is 0.2 of its hover (0.026), not 0.12 (0.9 of it)."""
    step = ControlStep.for_vehicle("fxt", mass_kg=0.027, hover_thrust=0.13)
    assert isinstance(step.thrust, ThrustModel)
    assert step.thrust.thr_min == pytest.approx(0.026)
    step = ControlStep.for_vehicle("fxt", mass_kg=0.027, hover_thrust=0.13, thr_min=0.05)
    assert step.thrust.thr_min == 0.05


@pytest.mark.parametrize(("kwargs", "field"), [
    (dict(hover_thrust=0.13, thr_min=0.13), "thr_min"),
    (dict(hover_thrust=0.5, thrust_min_n=10.0), "thrust_min_n"),
    (dict(hover_thrust=0.5, thrust_max_n=9.0), "thrust_max_n"),
    (dict(thrust_max_n=9.81), "thrust_max_n"),
    (dict(thrust_max_n=20.0, thrust_min_n=9.81), "thrust_min_n"),
])
def test_a_floor_or_ceiling_that_cannot_hold_the_vehicle_is_refused_at_construction(kwargs, field):
    with pytest.raises(ValueError) as exc:
        ControlStep.for_vehicle("fxt", mass_kg=1.0, **kwargs)
    assert str(exc.value).startswith(field + ":"), str(exc.value)


@settings(max_examples=60, deadline=None)
@given(mass=st.floats(0.01, 20.0), hover=st.floats(0.02, 0.95), f=st.floats(-1e4, 1e4))
def test_thrust_models_send_within_their_limits_and_round_trip(mass, hover, f):
    for tm in (vehicle_thrust(mass_kg=mass, g_m_s2=9.81, hover_thrust=hover),
               vehicle_thrust(mass_kg=mass, g_m_s2=9.81, thrust_max_n=mass * 9.81 / hover)):
        u, clamped = tm.to_normalized(f)
        n = tm.to_newton(u)
        assert tm.thrust_min_n - 1e-9 <= n <= tm.thrust_max_n + 1e-9
        assert clamped == (not tm.thrust_min_n <= f <= tm.thrust_max_n)
        if not clamped:
            assert math.isclose(n, f, rel_tol=1e-9, abs_tol=1e-9)
        assert tm.thrust_min_n == pytest.approx(0.2 * mass * 9.81)
    u, clamped = tm.to_normalized(math.nan)
    assert clamped and np.isfinite(u)


def test_loop_config_accepts_exactly_the_loop_sections_fields():
    cfg = loop_config({"thrust_lag": True, "tilt_rate_max_deg_s": 90.0, "takeoff_ramp_s": 1.5})
    assert cfg.thrust_lag and cfg.options.tilt_rate_max_rad_s == pytest.approx(math.pi / 2)
    assert cfg.controller_options(0.02, None).thrust_lag_s == 0.02
    assert loop_config(None).ideal and loop_config(None).controller_options(0.02, 0.1) is None
