"""Adaptive predefined-time disturbance observer (control-law.md section 7, eqs (20)-(23))."""

from __future__ import annotations

import numpy as np

from offboard_fxt.control.config import ObserverParams
from offboard_fxt.control.functions import observer_advance

MAX_SUB_DT_S = 1e-3
"""Largest internal Euler step [s]: the observer's local gain ``khat/eps_o`` is 100-150 1/s
with the defaults, so 1 ms keeps ``h * gain`` near 0.1, well inside Euler's stability limit
of 2, at any control rate."""


class AdaptiveObserver:
    """Adaptive predefined-time disturbance observer, vectorised over ``n_channels``.

    Implements eqs (20)-(23) of control-law.md section 7::

        sigma = v - xi
        xi'   = (F + G u) + dhat
        dhat  = [lam1 |sigma|^(1-p) + lam2 |sigma|^(1+p) + khat] tanh(sigma / eps_o)
        khat' = gamma (sigma tanh(sigma / eps_o) - mu khat)

    With the safeguards of :class:`ObserverParams` (dead zone ``sigma_dead_m_s``, bound
    ``k_max``, estimate clip ``dhat_max_m_s2``, ``freeze_when_saturated``; all off by default)
    the adaptation cannot wind up on a saturated command or drift on noise
    (:func:`~offboard_fxt.control.functions.observer_robust_rhs`).

    Between two samples the measured velocity is interpolated linearly and the states are
    integrated with Euler sub-steps of at most :data:`MAX_SUB_DT_S`.

    Parameters
    ----------
    params : ObserverParams
        ``Tp, p, eps_o, gamma, mu, k0``.
    n_channels : int
        Number of channels (3 for position, 3 for attitude, 6 for both).
    """

    def __init__(self, params: ObserverParams | None = None, n_channels: int = 3) -> None:
        self.params = params if params is not None else ObserverParams()
        self.n_channels = int(n_channels)
        self._op = self.params.as_array()
        self._rp = self.params.safeguards_array()
        self.xi = np.zeros(self.n_channels)
        self.khat = np.full(self.n_channels, self.params.k0)
        self.dhat = np.zeros(self.n_channels)
        self._v_prev = np.zeros(self.n_channels)

    def reset(self, v0) -> None:
        """Start at velocity ``v0`` with ``xi(0) = v0`` (so ``sigma(0) = 0``) and ``khat = k0``.

        Parameters
        ----------
        v0 : array_like (n_channels,)
            Measured velocity / rate at the start (units of the channel).
        """
        v = np.asarray(v0, dtype=float).reshape(self.n_channels)
        self.xi = v.copy()
        self._v_prev = v.copy()
        self.khat = np.full(self.n_channels, self.params.k0)
        self.dhat = np.zeros(self.n_channels)

    @property
    def sigma(self) -> np.ndarray:
        """Auxiliary variable ``sigma = v - xi`` at the last sample (eq (20))."""
        return self._v_prev - self.xi

    def update(self, dt_s: float, v, applied_accel, saturated: bool = False) -> np.ndarray:
        """Advance by ``dt_s`` to the new velocity sample and return the estimate.

        Parameters
        ----------
        dt_s : float
            Time since the previous sample [s] (0 recomputes the estimate only).
        v : array_like (n_channels,)
            Velocity / rate measured now (m/s or rad/s).
        applied_accel : array_like (n_channels,)
            Known acceleration ``F + G u`` applied since the previous sample (for position:
            ``(u1/m) R e3 - g e3`` in m/s^2).
        saturated : bool
            The command applied over the interval was saturated; with
            ``freeze_when_saturated`` the adaptive gain is held (conditional integration).

        Returns
        -------
        ndarray (n_channels,)
            ``dhat``, the disturbance estimate (units of acceleration of the channel).
        """
        if not dt_s >= 0.0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s!r}")
        # Own copies: the caller's arrays may be read-only views that change later.
        v = np.array(v, dtype=float).reshape(self.n_channels)
        a = np.array(applied_accel, dtype=float).reshape(self.n_channels)
        if observer_advance(self.xi, self.khat, self._v_prev, v, a, float(dt_s), MAX_SUB_DT_S,
                            self._op, self.dhat, self._rp,
                            bool(saturated and self.params.freeze_when_saturated)):
            self._v_prev = v
        # else: a bad sample is ignored and the last estimate kept
        return self.dhat.copy()
