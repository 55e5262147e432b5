"""Phase machine of the running gait, paper Sec. III-A.

flight -> stance when z < z_TD and zdot < 0; stance -> flight when t_s >= T_s.  The stance timer
counts whole ticks (t_s = n dt) so that a stance lasts exactly ceil(T_s / dt) ticks with no
floating-point drift; the flight timer t_f runs likewise.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from .steering import LEFT, RIGHT


class Phase(IntEnum):
    """Gait phase; the values are the ones written to the log."""

    FLIGHT = 0
    STANCE = 1


_FLIGHT, _STANCE = Phase.FLIGHT, Phase.STANCE
"""The members as module constants (an enum member's lookup on its class is slow)."""


def other_leg(leg: int) -> int:
    """The opposite leg (LEFT <-> RIGHT)."""
    return RIGHT if leg == LEFT else LEFT


@dataclass
class PhaseMachine:
    """Current phase, stance leg and timers.

    ``next_leg`` is the leg of the next (or current) stance; ``stance_ticks`` / ``flight_ticks``
    count ticks since the last transition.
    """

    dt: float
    stance_time: float
    next_leg: int = LEFT
    phase: Phase = Phase.FLIGHT
    stance_ticks: int = 0
    flight_ticks: int = 0

    @property
    def t_stance(self) -> float:
        """Time in stance t_s [s]."""
        return self.stance_ticks * self.dt

    @property
    def t_flight(self) -> float:
        """Time in flight t_f [s]."""
        return self.flight_ticks * self.dt

    @property
    def stance_leg(self) -> int:
        """Leg in stance, or -1 in flight."""
        return self.next_leg if self.phase is _STANCE else -1

    def touches_down(self, z: float, zdot: float, z_td: float) -> bool:
        """Flight -> stance condition: CoM below the touch-down height and descending."""
        return self.phase is _FLIGHT and z < z_td and zdot < 0.0

    def stance_over(self) -> bool:
        """Stance -> flight condition t_s >= T_s (with a tolerance of 1e-9 dt)."""
        return self.phase is _STANCE and self.stance_ticks * self.dt >= self.stance_time - 1e-9 * self.dt

    def start_stance(self) -> None:
        self.phase = _STANCE
        self.stance_ticks = 0

    def start_flight(self) -> None:
        self.phase = _FLIGHT
        self.flight_ticks = 0
        self.next_leg = other_leg(self.next_leg)

    def advance(self) -> None:
        """Count the tick that has just been commanded."""
        if self.phase is _STANCE:
            self.stance_ticks += 1
        else:
            self.flight_ticks += 1
