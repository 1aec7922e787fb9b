"""Explicit convergence-time bounds of control-law.md (Lemma 1, Proposition 1, Theorems 1, 2,
4, 5, 6), so a user can ask "what is my fixed-time bound for these gains?".

All functions are pure and return seconds (or the unit of the channel for residual sets).
"""

from __future__ import annotations

import math

from offboard_fxt.control.config import FxtGains, ObserverParams
from offboard_fxt.control.functions import TAU1


def _pos(name: str, v: float) -> float:
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be positive and finite, got {v!r}")
    return float(v)


def lemma1_bound(a: float, b: float, m: float, n: float) -> float:
    """Polyakov fixed-time bound ``1/(a (m-1)) + 1/(b (1-n))`` for ``V' <= -a V^m - b V^n``.

    Parameters
    ----------
    a, b : float
        Positive gains.
    m, n : float
        Exponents, ``m > 1`` and ``0 < n < 1``.

    Returns
    -------
    float
        Upper bound of the settling time [s].
    """
    _pos("a", a)
    _pos("b", b)
    if not (m > 1 and 0 < n < 1):
        raise ValueError(f"need m > 1 and 0 < n < 1, got m={m!r}, n={n!r}")
    return 1.0 / (a * (m - 1)) + 1.0 / (b * (1 - n))


def proposition1_integral(k1: float, k2: float, b: float) -> float:
    """``int_0^inf dx / (k1 vpow_b(x) + k2 x) = 2 ln(1 + k2/k1) / (b k2)`` (Proposition 1).

    Parameters
    ----------
    k1, k2 : float
        Positive gains (``k2 -> 0`` gives ``2 / (b k1)``).
    b : float
        Exponent offset, ``0 < b < 1``.

    Returns
    -------
    float
        The integral, i.e. the fixed-time bound of ``x' = -k1 vpow_b(x) - k2 x`` [s].
    """
    _pos("k1", k1)
    if not 0 < b < 1:
        raise ValueError(f"b must be in (0, 1), got {b!r}")
    if k2 == 0:
        return 2.0 / (b * k1)
    _pos("k2", k2)
    return 2.0 * math.log1p(k2 / k1) / (b * k2)


def theorem1_settling_time(v0: float, tp_s: float, p: float) -> float:
    """Settling time ``(2 Tp/pi) arctan(V0^(p/2))`` of Theorem 1 (always below ``Tp``).

    Parameters
    ----------
    v0 : float
        Initial Lyapunov value (>= 0).
    tp_s : float
        Predefined time [s].
    p : float
        ``0 < p < 1``.

    Returns
    -------
    float
        [s]
    """
    _pos("tp_s", tp_s)
    if v0 < 0:
        raise ValueError(f"v0 must be >= 0, got {v0!r}")
    return 2.0 * tp_s / math.pi * math.atan(v0 ** (p / 2.0))


def theorem2_residual(theta0: float, tp_s: float, p: float, k: float) -> float:
    """Size of the set ``Omega`` of Theorem 2: ``V <= min(R^(2/(2-p)), R^(2/(2+p)))``.

    ``R = theta0 p Tp / ((1-k) pi)``; ``V`` enters it within ``Tp / k``.
    """
    if not 0 < k < 1:
        raise ValueError(f"k must be in (0, 1), got {k!r}")
    r = theta0 * p * tp_s / ((1 - k) * math.pi)
    return min(r ** (2 / (2 - p)), r ** (2 / (2 + p)))


def theorem4_settling_time(x0: float, k1: float, k2: float, b: float) -> float:
    """Exact settling time of ``x' = -k1 vpow_b(x) - k2 x`` from ``x0`` (Theorem 4).

    Returns
    -------
    float
        [s]; below :func:`theorem4_bound` for every ``x0``.
    """
    ax = abs(x0)
    if ax == 0:
        return 0.0
    if ax <= 1:
        return math.log1p(k2 / k1 * ax**b) / (b * k2)
    return (math.log1p(k2 / k1) + math.log((k1 + k2) * ax**b / (k1 * ax**b + k2))) / (b * k2)


def theorem4_bound(k1: float, k2: float, b: float) -> float:
    """Fixed-time bound ``2 ln(1 + k2/k1)/(b k2)`` of Theorem 4 [s] (independent of ``x0``)."""
    return proposition1_integral(k1, k2, b)


def theorem5_bound(k1: float, k2: float, b: float, k3: float, eps: float, dbar: float,
                   k: float = 0.5) -> tuple[float, float]:
    """Smoothed, perturbed reaching law of Theorem 5.

    Parameters
    ----------
    k1, k2, b, k3, eps : float
        Gains of ``x' = -k1 |x|^eta tanh(x/eps) - k2 x - k3 tanh(x/eps) + Delta``.
    dbar : float
        Bound of ``|Delta|``.
    k : float
        Fraction ``0 < k < 1`` of the decay used for convergence (``k = 1`` is used when
        ``tau1 k3 >= dbar``).

    Returns
    -------
    time_s : float
        ``2 ln(1 + k2/(tau1 k1)) / (b k k2)``.
    x_res : float
        Residual ``max(eps, x*)`` with ``(1-k)(tau1 k1 vpow(x*) + k2 x*) = max(0, dbar - tau1 k3)``.
    """
    excess = max(0.0, dbar - TAU1 * k3)
    if excess == 0.0:
        k = 1.0
    elif not 0 < k < 1:
        raise ValueError(f"k must be in (0, 1), got {k!r}")
    t = 2.0 * math.log1p(k2 / (TAU1 * k1)) / (b * k * k2)
    if excess == 0.0:
        return t, eps
    target = excess / (1 - k)

    def f(xs):
        v = xs ** (1 + b) if xs >= 1 else xs ** (1 - b)
        return TAU1 * k1 * v + k2 * xs - target

    lo, hi = 0.0, 1.0
    while f(hi) < 0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return t, max(eps, hi)


def theorem6_bound(gains: FxtGains, observer: ObserverParams | None = None, *,
                   ideal: bool = True, k: float = 0.9, k_o: float = 0.9) -> float:
    """Fixed-time bound of the closed loop (57) per channel (Theorem 6) [s].

    Ideal form (``k = 1``, ``tau1 -> 1``, ``dtil = 0`` after ``Tp``)::

        Tp + 2 ln(1 + k2/k1)/(br k2) + 2 ln(1 + c2/c1)/(b c2)

    Practical form::

        Tp/k_o + 2 ln(1 + k2/(tau1 k1))/(br k k2) + 2 ln(1 + c2/c1)/(b k c2)

    Parameters
    ----------
    gains : FxtGains
        Surface and reaching-law gains.
    observer : ObserverParams, optional
        For ``Tp`` (default 2 s).
    ideal : bool
        Which form.
    k, k_o : float
        Fractions of the practical form.

    Returns
    -------
    float
        6.16 s for the position defaults and 3.48 s for the attitude defaults (ideal form).
    """
    tp = (observer or ObserverParams()).tp_s
    if ideal:
        return (tp + proposition1_integral(gains.k1, gains.k2, gains.br)
                + proposition1_integral(gains.c1, gains.c2, gains.b))
    return (tp / k_o + 2.0 * math.log1p(gains.k2 / (TAU1 * gains.k1)) / (gains.br * k * gains.k2)
            + 2.0 * math.log1p(gains.c2 / gains.c1) / (gains.b * k * gains.c2))


def fxt_local_gain(gains: FxtGains) -> float:
    """Effective linear gain of surface (51) near ``e = 0``: ``c1 (1+b) delta^-b + c2`` [1/s]."""
    return gains.c1 * (1 + gains.b) * gains.delta ** (-gains.b) + gains.c2


def smc_reaching_time(s0: float, k: float, q: float, dtil: float = 0.0) -> float:
    """SMC reaching-time bound ``ln(1 + q|s0|/(k - dtil))/q`` [s] (section 11); inf if ``k <= dtil``."""
    if k <= dtil:
        return math.inf
    return math.log1p(q * abs(s0) / (k - dtil)) / q


def ft_sliding_time(e_r: float, bf: float, p_over_q: float) -> float:
    """FT sliding time ``|e_r|^(1-Q/P) / (bf^(Q/P)(1 - Q/P))`` [s] (grows with ``e_r``)."""
    qp = 1.0 / p_over_q
    return abs(e_r) ** (1 - qp) / (bf**qp * (1 - qp))


__all__ = [
    "fxt_local_gain",
    "ft_sliding_time",
    "lemma1_bound",
    "proposition1_integral",
    "smc_reaching_time",
    "theorem1_settling_time",
    "theorem2_residual",
    "theorem4_bound",
    "theorem4_settling_time",
    "theorem5_bound",
    "theorem6_bound",
]
