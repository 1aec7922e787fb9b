"""A generated family of quadrotors for sweeps: motor lag, thrust-to-weight, mass, attitude loop.

``family_airframe(lag_s=0.08, thrust_to_weight=1.6, mass_kg=1.5, att=0.5)`` or, wherever an
airframe name is accepted (``sitl-plant --airframe``, ``offboard-fxt demo --airframe``,
``SimVehicle(...)``), the text form::

    family:lag=0.08,tw=1.6,mass=1.5,att=slow

Each member is PX4 SIH's quadx (``sih_quadx.yaml``) scaled:

* ``lag`` [s]: first-order motor time constant, both ways (sih_quadx: 0.05);
* ``tw`` [-]: thrust-to-weight ratio, ``hover_thrust = 1 / tw`` with the linear thrust model
  (sih_quadx: 2.04);
* ``mass`` [kg]: the body scales geometrically: arm length and landing gear ``* mass^(1/3)``
  (sih_quadx: 0.2 m arm; the gear's tip angle is kept), inertia
  ``(0.025, 0.025, 0.030) kg m^2 * mass^(5/3)``, drag ``KDV * mass^(2/3)``, angular damping
  ``KDW * mass^(5/3)``;
* ``att``: ``slow`` (0.5), ``default`` (1), ``fast`` (2) or a factor in [0.25, 4]: the attitude
  loop's bandwidth relative to PX4's defaults on sih_quadx. The rate gains are first rescaled so
  that the rate loop of every member has sih_quadx's closed-loop dynamics (torque authority per
  inertia differs with ``tw`` and ``mass``), then the angle P and rate P, I, D are multiplied by
  the factor;
* ``est``: ``sih`` (default: sih_quadx's reporting model and IMU noise), ``ekf2``
  (sih_quadx_ekf2's: EKF2's measured estimate error, with SIH's own ground contact) or ``none``
  (the truth).

Ranges accepted (a wider margin around the sweep's 10-100 ms, 1.5-4 and 0.5-5 kg): lag
0.005-0.2 s, tw 1.2-6, mass 0.2-10 kg.
"""

from __future__ import annotations

import math
from dataclasses import replace

from offboard_fxt.errors import ConfigError

FAMILY_PREFIX = "family:"
LIMITS = {"lag": (0.005, 0.2), "tw": (1.2, 6.0), "mass": (0.2, 10.0), "att": (0.25, 4.0)}
ATT_WORDS = {"slow": 0.5, "default": 1.0, "fast": 2.0}

# PX4 v1.16 defaults scaled (sitl_plant.params): angle P and rate P, I, D per axis.
_ATT_P = ("MC_ROLL_P", "MC_PITCH_P", "MC_YAW_P")
_RATE = {
    0: ("MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D"),
    1: ("MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D"),
    2: ("MC_YAWRATE_P", "MC_YAWRATE_I", "MC_YAWRATE_D"),
}


def family_airframe(lag_s: float = 0.05, thrust_to_weight: float | None = None, mass_kg: float = 1.0,
                    att: float = 1.0, estimate: bool | str = True, name: str | None = None):
    """A member of the family (see the module docstring).

    Parameters
    ----------
    lag_s : float
        Motor time constant [s].
    thrust_to_weight : float, optional
        Thrust-to-weight ratio (default sih_quadx's 20 N / 9.81 N).
    mass_kg : float
        Mass [kg].
    att : float
        Attitude loop bandwidth factor (1: PX4 defaults on sih_quadx).
    estimate : bool or str
        Keep sih_quadx's reporting model and IMU noise (False: report the truth; ``"ekf2"``:
        sih_quadx_ekf2's, EKF2's measured estimate error, with SIH's own ground contact).
    name : str, optional
        Name of the airframe (default: the ``family:...`` text).

    Returns
    -------
    sitl_plant.airframe.Airframe

    Raises
    ------
    ConfigError
        A value outside :data:`LIMITS`.
    """
    from sitl_plant.airframe import TRUTH, Rotor, load_airframe
    from sitl_plant.params import PX4_DEFAULTS

    # sih_quadx_ekf2 is sih_quadx with EKF2's estimate error and SIH's own ground contact
    base = load_airframe("sih_quadx_ekf2" if estimate == "ekf2" else "sih_quadx")
    tw0 = 1.0 / base.hover_thrust
    tw = tw0 if thrust_to_weight is None else float(thrust_to_weight)
    where = name or family_text(lag_s, tw, mass_kg, att, estimate)
    for key, v in (("lag", lag_s), ("tw", tw), ("mass", mass_kg), ("att", att)):
        lo, hi = LIMITS[key]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
            raise ConfigError(where, key, f"must be in [{lo:g}, {hi:g}], got {v!r}")
    m = float(mass_kg)
    s_len = m ** (1.0 / 3.0)
    s_inertia = m ** (5.0 / 3.0)
    rotors = tuple(Rotor(r.x_m * s_len, r.y_m * s_len, r.spin) for r in base.rotors)
    # Torque authority per inertia relative to sih_quadx (roll/pitch: T_max L / I; yaw:
    # T_max k_yaw / I): the rate gains are divided by it so each member's rate loop matches.
    authority_rp = (tw / tw0) * m * s_len / s_inertia
    authority_y = (tw / tw0) * m / s_inertia
    defaults = {n: v for n, _, v in PX4_DEFAULTS}
    params = [(p, defaults[p] * att) for p in _ATT_P]
    for axis, names in _RATE.items():
        k = (authority_y if axis == 2 else authority_rp)
        params += [(p, defaults[p] * att / k) for p in names]
    return replace(
        base,
        name=where,
        mass_kg=m,
        inertia_kg_m2=tuple(i * s_inertia for i in base.inertia_kg_m2),
        hover_thrust=1.0 / tw,
        motor_tau_up_s=float(lag_s),
        motor_tau_down_s=float(lag_s),
        drag_lin_n_s_m=tuple(d * m ** (2.0 / 3.0) for d in base.drag_lin_n_s_m),
        drag_ang_n_m_s=tuple(d * s_inertia for d in base.drag_ang_n_m_s),
        rotors=rotors,
        landing_gear=base.gear.scaled(s_len),
        imu_noise=base.imu_noise if estimate else None,
        estimate=base.estimate if estimate else TRUTH,
        autopilot_params=tuple(params),
        source=where,
    )


SWEEP_CORNERS = {"lag": (0.01, 0.1), "tw": (1.5, 4.0), "mass": (0.5, 5.0), "att": (0.5, 2.0)}
"""The sweep's ranges: motor lag [s], thrust-to-weight, mass [kg], attitude factor."""


def sweep_texts(lag=SWEEP_CORNERS["lag"], tw=SWEEP_CORNERS["tw"], mass=SWEEP_CORNERS["mass"],
                att=SWEEP_CORNERS["att"], estimate: bool | str = True) -> list[str]:
    """``family:`` texts of every combination of the given values (default: the 16 corners of
    the sweep), lag varying slowest; each loads with :func:`sitl_plant.airframe.load_airframe`."""
    return [family_text(a, b, c, d, estimate) for a in lag for b in tw for c in mass for d in att]


def family_text(lag_s: float, tw: float, mass_kg: float, att: float, estimate: bool | str = True) -> str:
    """The ``family:...`` text of a member (``estimate`` as :func:`family_airframe` takes it)."""
    text = f"{FAMILY_PREFIX}lag={lag_s:g},tw={tw:.4g},mass={mass_kg:g},att={att:g}"
    if estimate == "ekf2":
        return text + ",est=ekf2"
    return text if estimate else text + ",est=none"


def parse_family(text: str):
    """Build the member named by ``family:KEY=VALUE,...`` (keys lag, tw, mass, att, est: sih,
    ekf2 or none).

    Raises
    ------
    ConfigError
        Naming the text, the key and the bad value.
    """
    body = text[len(FAMILY_PREFIX):] if text.startswith(FAMILY_PREFIX) else text
    kw: dict = {}
    keys = {"lag": "lag_s", "tw": "thrust_to_weight", "mass": "mass_kg", "att": "att", "est": "estimate"}
    for item in filter(None, (p.strip() for p in body.split(","))):
        key, sep, value = item.partition("=")
        key = key.strip().lower()
        value = value.strip().lower()
        if not sep or key not in keys:
            raise ConfigError(text, key or item, f"expected KEY=VALUE with KEY one of {', '.join(keys)}")
        if keys[key] in kw:
            raise ConfigError(text, key, "given twice")
        if key == "est":
            if value not in ("sih", "ekf2", "none"):
                raise ConfigError(text, "est", f"expected sih, ekf2 or none, got {value!r}")
            kw["estimate"] = "ekf2" if value == "ekf2" else value == "sih"
            continue
        if key == "att" and value in ATT_WORDS:
            kw["att"] = ATT_WORDS[value]
            continue
        try:
            kw[keys[key]] = float(value)
        except ValueError:
            raise ConfigError(text, key, f"expected a number, got {value!r}") from None
    return family_airframe(name=text, **kw)
