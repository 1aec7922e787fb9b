"""Build any position controller by name.

Every position controller class follows one constructor convention::

    Cls(*, mass_kg, g_m_s2, gains, observer: AdaptiveObserver | None, limits: Limits)

The factory builds the 3-channel observer and hands it in (a controller whose registry entry,
:data:`offboard_fxt.control.config.CONTROLLERS`, says ``uses_observer=False`` gets
``observer=None``). Classes are looked up lazily, so a controller family whose module is not
installed only fails when asked for, with a clear message.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Mapping
from typing import Any

from offboard_fxt.control.base import PositionController
from offboard_fxt.control.config import (
    CONTROLLER_NAMES,
    Limits,
    LoopOptions,
    ObserverParams,
    controller_entry,
    load_ref,
    make_gains,
    make_limits,
    make_loop_options,
    make_observer_params,
)
from offboard_fxt.control.observer import AdaptiveObserver

__all__ = ["CONTROLLER_NAMES", "controller_class", "make_position_controller", "make_observer"]


def controller_class(name: str) -> type:
    """The class implementing controller ``name`` (ValueError if unknown or missing)."""
    return load_ref(controller_entry(name).factory)


def make_observer(observer: ObserverParams | Mapping[str, Any] | None = None,
                  n_channels: int = 3) -> AdaptiveObserver:
    """An :class:`AdaptiveObserver` from parameters or a mapping over the defaults."""
    return AdaptiveObserver(make_observer_params(observer), n_channels)


def make_position_controller(
    name: str,
    *,
    mass_kg: float,
    g_m_s2: float,
    gains: Mapping[str, Any] | Any | None = None,
    observer: ObserverParams | Mapping[str, Any] | None = None,
    limits: Limits | Mapping[str, Any] | None = None,
    loop: LoopOptions | Mapping[str, Any] | None = None,
) -> PositionController:
    """Build position controller ``name`` with its observer and limits.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.
    mass_kg : float
        Vehicle mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    gains : mapping, gain dataclass or None
        Overrides of the position-loop defaults of control-law.md section 13.
    observer : ObserverParams, mapping or None
        Observer parameters (None = defaults of section 13).
    limits : Limits, mapping or None
        Guards of eq (3) (None = defaults: 35 deg tilt, ``U_z >= -0.8 g``).
    loop : LoopOptions, mapping or None
        Thrust lag, state prediction, rate limits and velocity filter (None = the paper's ideal
        loop); only controllers whose constructor takes ``loop`` use it.

    Returns
    -------
    PositionController

    Raises
    ------
    ValueError
        Unknown name, missing module, unknown field or out-of-range value (message names
        the field).
    """
    entry = controller_entry(name)
    cls = load_ref(entry.factory)
    g = make_gains(name, gains)
    lim = make_limits(limits)
    obs = make_observer(observer, 3) if entry.uses_observer else None
    kw = {}
    opts = make_loop_options(loop)
    if "loop" in inspect.signature(cls).parameters:
        kw["loop"] = opts
    elif not opts.ideal:
        on = [f.name for f in dataclasses.fields(opts) if getattr(opts, f.name) != getattr(LoopOptions(), f.name)]
        raise ValueError(f"loop: controller {name} cannot use loop options ({', '.join(on)} given); "
                         "only the sliding-mode laws implement them")
    return cls(mass_kg=mass_kg, g_m_s2=g_m_s2, gains=g, observer=obs, limits=lim, **kw)
