"""Control-surface faults: an actuator stuck at an angle, or a loss of a fraction of its effectiveness.

A stuck actuator ignores its command from ``onset_s`` on and drives (at its rate limit) to the stuck
angle, then stays; ``onset_s = 0`` is a flight that took off with the surface fixed, as in the paper's
tests. The FCC keeps commanding it: the log shows the command, never the surface. A loss of
effectiveness leaves the surface moving but scales its aerodynamic effect by ``1 - loss_fraction``
(battle damage, a partly detached surface; paper Sec. 3.3 "20~30 % control surface loss").

Effective derivatives: an estimator that regresses on the COMMANDED mean surface sees each control
derivative scaled by the mean, over the surface's two halves, of each half's remaining effect
(0 if stuck, 1 - loss if damaged, 1 if healthy): right elevator stuck -> Cm_de / 2; both elevator halves
30 % loss -> 0.7 Cm_de. The stuck half's fixed deflection only moves the trim.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from durumi_fdi.errors import ConfigError
from durumi_fdi.model.aero import CONTROL_DERIVATIVES, SURFACE_INPUTS
from durumi_fdi.model.aircraft import Aero
from durumi_fdi.names import ACTUATORS

STUCK = "stuck"
LOSS = "loss"


@dataclass(frozen=True)
class Fault:
    """One actuator fault.

    Parameters
    ----------
    actuator
        One of ``names.ACTUATORS``.
    kind
        ``"stuck"`` or ``"loss"``.
    angle_rad
        Stuck position [rad] (``stuck`` only), project sign conventions.
    loss_fraction
        Fraction of effectiveness lost, 0..1 (``loss`` only).
    onset_s
        Time the fault starts [s from the start of the flight].
    """

    actuator: str
    kind: str
    angle_rad: float = 0.0
    loss_fraction: float = 0.0
    onset_s: float = 0.0

    def __post_init__(self) -> None:
        if self.actuator not in ACTUATORS:
            raise ValueError(f"unknown actuator {self.actuator!r} (known: {', '.join(ACTUATORS)})")
        if self.kind not in (STUCK, LOSS):
            raise ValueError(f"fault kind must be 'stuck' or 'loss', not {self.kind!r}")
        if self.kind == LOSS and not 0.0 <= self.loss_fraction <= 1.0:
            raise ValueError(f"loss_fraction must be in 0..1, got {self.loss_fraction}")
        if self.onset_s < 0 or not math.isfinite(self.onset_s):
            raise ValueError(f"onset_s must be >= 0, got {self.onset_s}")

    @property
    def surface(self) -> str:
        """``elevator``, ``aileron`` or ``rudder``."""
        return self.actuator.split("_")[0]

    def remaining(self) -> float:
        """Share of this actuator's effect left on the commanded surface once active (0 if stuck)."""
        return 0.0 if self.kind == STUCK else 1.0 - self.loss_fraction

    def to_json(self) -> dict:
        """The sidecar form (``faults`` entries of ``<stem>.truth.json``)."""
        return {"actuator": self.actuator, "kind": self.kind,
                "angle_rad": float(self.angle_rad) if self.kind == STUCK else 0.0,
                "loss_fraction": float(self.loss_fraction) if self.kind == LOSS else 0.0,
                "onset_s": float(self.onset_s)}


def check_faults(faults: Sequence[Fault], where: str = "faults") -> tuple[Fault, ...]:
    """Reject two faults on one actuator (ConfigError naming the actuator); returns them as a tuple."""
    seen: set[str] = set()
    for f in faults:
        if f.actuator in seen:
            raise ConfigError(f"two faults on actuator {f.actuator}", place=where)
        seen.add(f.actuator)
    return tuple(faults)


def active(faults: Iterable[Fault], t: float) -> list[Fault]:
    """The faults active at time ``t`` [s]."""
    return [f for f in faults if t >= f.onset_s]


def effectiveness(faults: Iterable[Fault], t: float = math.inf) -> list[float]:
    """Per-actuator (``names.ACTUATORS`` order) multiplier of the aerodynamic effect at time ``t``.

    Stuck actuators keep full aerodynamic effect of their (fixed) position: 1. Loss: 1 - fraction.
    """
    eff = [1.0] * len(ACTUATORS)
    for f in active(faults, t):
        if f.kind == LOSS:
            eff[ACTUATORS.index(f.actuator)] = 1.0 - f.loss_fraction
    return eff


def stuck_positions(faults: Iterable[Fault], t: float = math.inf) -> list[float | None]:
    """Per-actuator stuck angle [rad] at time ``t``, None where the actuator follows its command."""
    out: list[float | None] = [None] * len(ACTUATORS)
    for f in active(faults, t):
        if f.kind == STUCK:
            out[ACTUATORS.index(f.actuator)] = f.angle_rad
    return out


def surface_gains(faults: Iterable[Fault], t: float = math.inf) -> dict[str, float]:
    """Surface -> factor on its control derivatives as seen from the commanded mean surface.

    The mean over the surface's two actuators of their remaining share (see module docstring).
    """
    remaining = {a: 1.0 for a in ACTUATORS}
    for f in active(faults, t):
        remaining[f.actuator] = f.remaining()
    out = {}
    for s in SURFACE_INPUTS:
        halves = [a for a in ACTUATORS if a.startswith(s + "_")]
        out[s] = sum(remaining[a] for a in halves) / len(halves)
    return out


def effective_derivatives(aero: Aero, faults: Iterable[Fault]) -> dict[str, float]:
    """All derivatives (display names) as an estimator regressing on commanded surfaces finds them.

    Evaluated once every fault is active; derivatives not multiplying a surface are unchanged.
    """
    gains = surface_gains(list(faults))
    out = aero.as_dict()
    for s, derivs in CONTROL_DERIVATIVES.items():
        for d in derivs:
            out[d] = out[d] * gains[s]
    return out
