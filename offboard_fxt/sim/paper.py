"""One call per paper run: the section-13 scenario for a controller, a disturbance case and a
timing mode (continuous, or discrete at a control rate)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from offboard_fxt.control.bounds import theorem6_bound
from offboard_fxt.control.config import (
    CONTROLLERS,
    SLIDING_MODE_NAMES,
    CommandFilterParams,
    make_gains,
    make_limits,
    make_observer_params,
)
from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.disturbances import make_disturbance
from offboard_fxt.model import PAPER_QUAD
from offboard_fxt.sim.closed_loop import SimResult, run_closed_loop, run_continuous
from offboard_fxt.sim.scenario import PAPER_DURATION_S, PAPER_REFERENCE

PAPER_CONTROLLERS = ("fxt", "ft", "smc")
"""The paper's comparison."""

ABLATIONS = ("smc-tanh", "ft-tanh", "fxt-singular")
"""Extra runs of ``compare --ablations`` (section 11 and the (46) singularity demo)."""


def fixed_time_bound(name: str, gains=None, observer=None) -> float | None:
    """Theorem-6 ideal bound of the position loop for ``name`` (None where it does not apply).

    It applies to the FxT family (surfaces (42)/(51) with the fixed-time reaching law); SMC,
    FT and the baselines have no fixed-time bound.
    """
    if name not in ("fxt", "fxt-singular"):
        return None
    return theorem6_bound(make_gains(name, gains), make_observer_params(observer))


def run_paper(
    name: str,
    case: str | int = 1,
    *,
    seed: int = 1,
    duration_s: float = PAPER_DURATION_S,
    control_rate_hz: float | None = None,
    dt_s: float = 1e-3,
    gains=None,
    observer=None,
    record_every: int = 1,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Run the paper scenario (spiral, initial state and disturbance of section 13).

    Parameters
    ----------
    name : str
        Controller name (any of the factory's; continuous mode only for the sliding-mode laws).
    case : {"none", 1, 2}
        Disturbance case; case 2 uses ``seed`` (same realisation for every controller).
    seed : int
        Seed of case 2.
    duration_s : float
        Simulated time [s].
    control_rate_hz : float or None
        None = continuous mode (controllers inside the integrator, like the paper's Simulink
        model); a rate = discrete mode with zero-order hold.
    dt_s : float
        Integration step [s].
    gains, observer : mapping, optional
        Overrides of the position gains / observer parameters.
    record_every : int
        Record one row every that many steps.
    progress : callable, optional
        Fraction-done callback.

    Returns
    -------
    SimResult
        ``meta`` carries ``case``, ``seed`` and ``fixed_time_bound_s``.
    """
    dist = make_disturbance(case, duration_s, seed=seed, dt_s=dt_s)
    if control_rate_hz is None:
        if name not in SLIDING_MODE_NAMES:
            raise ValueError(
                f"continuous mode supports {', '.join(SLIDING_MODE_NAMES)}; use a control rate "
                f"for {name!r}"
            )
        res = run_continuous(name, gains=gains, observer=observer, disturbance=dist,
                             duration_s=duration_s, dt_s=dt_s, record_every=record_every,
                             progress=progress)
    else:
        ctrl = make_position_controller(name, mass_kg=PAPER_QUAD.mass_kg,
                                        g_m_s2=PAPER_QUAD.g_m_s2, gains=gains, observer=observer)
        res = run_closed_loop(ctrl, PAPER_REFERENCE, duration_s, disturbance=dist,
                              control_rate_hz=control_rate_hz, dt_s=dt_s,
                              record_every=record_every, progress=progress)
    res.meta.update(case=str(case), seed=int(seed),
                    fixed_time_bound_s=fixed_time_bound(name, gains, observer),
                    configuration=run_configuration(name, gains, observer))
    return res


def run_configuration(name: str, gains=None, observer=None) -> dict:
    """Every parameter a paper run uses (for the run header / ``run.json``)."""
    att = name if name in SLIDING_MODE_NAMES else "fxt"
    out = {
        "controller": name,
        "position_gains": dataclasses.asdict(make_gains(name, gains)),
        "attitude_law": att,
        "attitude_gains": dataclasses.asdict(make_gains(att, None, loop="attitude")),
        # a controller without a position observer (pid) has none to record
        "observer": (dataclasses.asdict(make_observer_params(observer))
                     if CONTROLLERS[name].uses_observer else None),
        "attitude_observer": dataclasses.asdict(make_observer_params(None)),
        "limits": dataclasses.asdict(make_limits(None)),
        "command_filter": dataclasses.asdict(CommandFilterParams()),
        "quad": dataclasses.asdict(PAPER_QUAD),
        "reference": dataclasses.asdict(PAPER_REFERENCE),
    }
    return out
