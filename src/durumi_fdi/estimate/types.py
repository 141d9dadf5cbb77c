"""Typed results shared by segment, estimate and detect.

These small dataclasses are what the pure functions exchange; the jobs turn them into MCAP channels
(``/segments``, ``/estimates``) and back.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: Window kinds written by the segmenter.
TRIM = "trim"  # trimmed level flight, no excitation
EXCITATION = "excitation"  # a doublet / 3-2-1-1 / multisine on one surface (inside or after a trim window)

#: Estimate status values.
OK = "ok"
INSUFFICIENT_EXCITATION = "insufficient_excitation"
INSUFFICIENT_DATA = "insufficient_data"


@dataclass(frozen=True)
class Window:
    """A time window of a flight.

    Parameters
    ----------
    start_ns, end_ns
        Window bounds, log time [ns], ``start_ns <= t < end_ns``.
    kind
        :data:`TRIM` or :data:`EXCITATION`.
    surface
        Surface excited (``elevator``, ``aileron``, ``rudder``) or ``none`` for a trim window.
    quality
        Figures the segmenter measured: e.g. ``airspeed_std`` [m/s], ``altitude_rate`` [m/s],
        ``rate_rms`` [rad/s], ``excitation_rms`` [rad].
    """

    start_ns: int
    end_ns: int
    kind: str
    surface: str = "none"
    quality: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9


@dataclass
class WindowEstimate:
    """Stability and control derivatives estimated over one window.

    Parameters
    ----------
    window
        The window estimated.
    status
        :data:`OK`, :data:`INSUFFICIENT_EXCITATION` or :data:`INSUFFICIENT_DATA`; when not OK, ``values``
        may be empty and must not be used for decisions.
    values, stderr
        Non-dimensional coefficient (display names of :data:`durumi_fdi.names.COEFFICIENTS`, e.g.
        ``"Cm_de"``) -> estimate and its standard error (corrected for coloured residuals).
    fit
        Fit figures, e.g. ``r2_pitch``, ``cond_long`` (condition number), ``dof``.
    trim
        Trim values over the window: commanded surfaces [rad] (``elevator``, ``aileron``, ``rudder``,
        and per actuator), ``alpha`` [rad], ``airspeed`` [m/s], ``qbar`` [Pa].
    dimensional
        Dimensional rows of A and B of Eqs. 3-4 (e.g. ``M_alpha``, ``M_q``, ``M_de``) in SI.
    reason
        Why the status is not OK, in words.
    """

    window: Window
    status: str
    values: dict[str, float] = field(default_factory=dict)
    stderr: dict[str, float] = field(default_factory=dict)
    fit: dict[str, float] = field(default_factory=dict)
    trim: dict[str, float] = field(default_factory=dict)
    dimensional: dict[str, float] = field(default_factory=dict)
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.status == OK
