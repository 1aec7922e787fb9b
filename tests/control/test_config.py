"""Gain schema, defaults of control-law.md section 13, and the factory."""

import dataclasses
import math

import pytest

from offboard_fxt.control import config as cfg
from offboard_fxt.control.base import PositionController
from offboard_fxt.control.factory import CONTROLLER_NAMES, make_position_controller


def test_position_and_attitude_defaults_are_the_section_13_rows():
    # GIVEN the documented defaults THEN the dataclasses carry exactly those numbers
    assert dataclasses.asdict(cfg.default_gains("fxt")) == dict(
        c1=1.0, c2=1.0, b=0.5, delta=0.05, k1=2.0, k2=2.0, br=0.5, k3=0.3, eps=0.05)
    assert dataclasses.asdict(cfg.default_gains("fxt", "attitude")) == dict(
        c1=3.0, c2=3.0, b=0.5, delta=0.02, k1=5.0, k2=5.0, br=0.5, k3=0.5, eps=0.02)
    assert dataclasses.asdict(cfg.default_gains("smc")) == dict(c=2.0, k=0.3, q=2.0, eps=0.05)
    assert dataclasses.asdict(cfg.default_gains("smc", "attitude")) == dict(c=6.0, k=0.5, q=5.0, eps=0.02)
    assert dataclasses.asdict(cfg.default_gains("ft")) == dict(bf=2.0, p_over_q=5 / 3, k=0.3, q=2.0, eps=0.05)
    assert dataclasses.asdict(cfg.default_gains("ft", "attitude")) == dict(
        bf=2.0, p_over_q=5 / 3, k=0.5, q=10.0, eps=0.02)
    assert dataclasses.asdict(cfg.ObserverParams()) == dict(
        tp_s=2.0, p=0.5, eps_o=0.005, gamma=200.0, mu=0.001, k0=0.0,
        # the flight safeguards, all off: the paper's observer
        sigma_dead_m_s=0.0, k_max=None, dhat_max_m_s2=None, freeze_when_saturated=False)
    assert dataclasses.asdict(cfg.CommandFilterParams()) == dict(wf_rad_s=40.0, zf=1.0)


def test_limit_defaults_are_35_degrees_and_uz_at_least_minus_0_8_g():
    lim = cfg.Limits()
    assert lim.max_tilt_rad == math.radians(35.0)
    assert lim.uz_min_factor == -0.8
    assert lim.thrust_min_n == 0.0
    assert lim.thrust_max_n is None
    assert lim.max_total_tilt_rad is None


@pytest.mark.parametrize("name", cfg.SLIDING_MODE_NAMES)
@pytest.mark.parametrize("loop", ["position", "attitude"])
def test_schema_defaults_equal_the_dataclass_defaults_and_every_field_has_a_unit(name, loop):
    schema = cfg.gain_schema(name, loop)
    g = cfg.default_gains(name, loop)
    assert set(schema) == {f.name for f in dataclasses.fields(g)}
    for field, spec in schema.items():
        assert spec.default == getattr(g, field)
        assert spec.unit and spec.description


def test_make_gains_overrides_one_field_and_keeps_the_others():
    g = cfg.make_gains("fxt", {"k3": 0.6})
    assert g.k3 == 0.6 and g.c1 == 1.0


@pytest.mark.parametrize(
    "mapping,field,fragment",
    [
        ({"b": 1.5}, "b", "out of range"),
        ({"b": 0.0}, "b", "out of range"),
        ({"delta": float("nan")}, "delta", "finite"),
        ({"k1": "fast"}, "k1", "expected a number"),
        ({"k1": True}, "k1", "expected a number"),
        ({"kk": 1.0}, "kk", "unknown"),
    ],
)
def test_make_gains_rejects_bad_values_with_a_message_naming_the_field(mapping, field, fragment):
    with pytest.raises(ValueError) as exc:
        cfg.make_gains("fxt", mapping)
    msg = str(exc.value)
    assert msg.startswith(field + ":") and fragment in msg


def test_ft_exponent_must_lie_strictly_between_one_and_two():
    with pytest.raises(ValueError, match="p_over_q"):
        cfg.make_gains("ft", {"p_over_q": 2.0})
    with pytest.raises(ValueError, match="p_over_q"):
        cfg.make_gains("ft", {"p_over_q": 1.0})


def test_limits_reject_a_maximum_thrust_below_the_minimum():
    with pytest.raises(ValueError, match="thrust_max_n"):
        cfg.make_limits({"thrust_min_n": 10.0, "thrust_max_n": 5.0})


def test_unknown_controller_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match="unknown controller 'lqr'.*fxt"):
        cfg.make_gains("lqr", {})


def test_a_registered_controller_whose_module_is_missing_fails_with_a_clear_message(monkeypatch):
    entry = cfg.ControllerEntry("mpc", "offboard_fxt.control.not_there:MpcGains",
                                "offboard_fxt.control.not_there:Mpc")
    monkeypatch.setitem(cfg.CONTROLLERS, "mpc", entry)
    with pytest.raises(ValueError, match="not_there is not available"):
        cfg.make_gains("mpc", {})


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_factory_builds_every_named_controller_with_the_shared_interface(name):
    c = make_position_controller(name, mass_kg=2.0, g_m_s2=9.8)
    assert isinstance(c, PositionController)
    assert c.name == name


def test_factory_hands_in_an_observer_with_the_given_parameters_and_limits():
    c = make_position_controller("fxt", mass_kg=2.0, g_m_s2=9.8, gains={"k3": 0.4},
                                 observer={"tp_s": 1.0}, limits={"max_tilt_rad": 0.3})
    assert c.observer.params.tp_s == 1.0 and c.observer.n_channels == 3
    assert c.gains.k3 == 0.4 and c.limits.max_tilt_rad == 0.3


def test_factory_rejects_an_unknown_observer_field():
    with pytest.raises(ValueError, match="^tp:"):
        make_position_controller("smc", mass_kg=2.0, g_m_s2=9.8, observer={"tp": 1.0})


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_the_registry_entry_decides_the_gains_class_and_the_observer(name):
    # GIVEN a controller's one registry entry WHEN the factory builds it
    entry = cfg.CONTROLLERS[name]
    c = make_position_controller(name, mass_kg=2.0, g_m_s2=9.8)
    # THEN its gains are the entry's class and it has an observer exactly when the entry says so
    assert type(c.gains) is cfg.load_ref(entry.gains)
    assert (getattr(c, "observer", None) is not None) == entry.uses_observer
