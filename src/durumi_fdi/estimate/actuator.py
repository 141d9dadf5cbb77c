"""From the commanded surface to the surface position the aircraft feels: a first-order servo lag.

The log records what the FCC commanded; a servo follows with a lag (DURUMI-II-class hobby servos: time
constant ~40 ms). In the 0.02-1 Hz band that is only 1-15 deg of phase, but the equation-error estimates
are very sensitive to it: alpha and the elevator are nearly collinear below the short-period frequency,
so a few milliseconds of input timing error shift ``Cm_alpha``, ``Cm_q`` and ``Cm_de`` by several per cent
(measured: a 40 ms lag ignored biases them by 30-45 % on the simulator). When the aircraft file gives the
servo time constant, the regressor is the commanded value passed through the exact discretisation of that
lag, for commands held between samples (zero-order hold)::

    y(t_k) = a y(t_{k-1}) + (1 - a) u_{k-1},   a = exp(-dt / tau)

and, for a simulator whose surfaces are held constant over integration steps of ``hold_step_s`` and
updated at the start of each step, averaged the way that staircase averages around the sample instant,
``(y(t_k) + y(t_k + hold_step_s)) / 2`` (a continuous servo, as in flight, is ``hold_step_s = 0``). This
sub-sample detail matters: on the project's simulator (100 Hz steps) it moves ``Cm_de`` by ~10 %. The filter is
causal and keeps its state, so streaming and batch produce the same samples.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter


class LagFilter:
    """First-order lag of a held command, streaming.

    Parameters
    ----------
    tau_s
        Servo time constant [s]; 0 passes the command through unchanged.
    dt
        Sample interval [s].
    hold_step_s
        Step of a simulator's surface staircase [s], ``0 <= hold_step_s < dt`` (0 for a real servo).
    initial
        Surface position at the first sample (e.g. the trim); default the first command.
    """

    def __init__(self, tau_s: float, dt: float, hold_step_s: float = 0.0, initial: float | None = None):
        if tau_s < 0 or dt <= 0 or not (0 <= hold_step_s < dt):
            raise ValueError("need tau_s >= 0, dt > 0 and 0 <= hold_step_s < dt")
        self.tau_s = float(tau_s)
        self.dt = float(dt)
        self.hold_step_s = float(hold_step_s)
        self._a = math.exp(-dt / tau_s) if tau_s > 0 else 0.0
        self._c = 0.5 * (1.0 - math.exp(-hold_step_s / tau_s)) if tau_s > 0 else 0.0
        self._initial = initial
        self._y_prev: float | None = None  # lag output at the last sample instant
        self._u_prev = 0.0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Filter a block of commands (continuing from the previous block)."""
        u = np.asarray(u, dtype=np.float64)
        if self.tau_s == 0 or len(u) == 0:
            return u.copy()
        if self._y_prev is None:  # start in steady state
            start = float(u[0]) if self._initial is None or not math.isfinite(self._initial) else self._initial
            self._y_prev = start
            self._u_prev = start
        # y_k = a y_{k-1} + (1-a) u_{k-1}, continuing from the previous block
        drive = np.concatenate([[self._u_prev], u[:-1]])
        y, _ = lfilter([1.0 - self._a], [1.0, -self._a], drive, zi=[self._a * self._y_prev])
        self._y_prev = float(y[-1])
        self._u_prev = float(u[-1])
        return y + (u - y) * self._c
