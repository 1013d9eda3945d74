"""Watching live elastic-layer changes for the transient they cause. No ROS import.

Changing Ks3 while the vehicle runs changes the elastic-layer force at once by ΔKs3 times the
layer's current deflection; at 1e2 → 1e10 N/m that is a hub acceleration of 1e5 m/s² and more,
and even a ramp over 0.5 s leaves some ten times the running peak. A ramp bounds it; only a
measurement tells. :class:`TransientWatch` compares the peak hub acceleration in the window
after a change (the ramp plus :data:`SETTLE_S`) with the peak of the :data:`HISTORY_S` before
it; above :data:`TRANSIENT_FACTOR` times that the change is reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['HISTORY_S', 'SETTLE_S', 'TRANSIENT_FACTOR', 'Transient', 'TransientWatch']

HISTORY_S = 1.0
"""Time before a change (s) whose peak is the reference."""
SETTLE_S = 0.5
"""Time after the end of the ramp (s) still counted to the change's window."""
TRANSIENT_FACTOR = 3.0
"""A window peak above this multiple of the reference peak is a transient."""
FLOOR_M_PER_S2 = 1.0
"""Peaks below this (m/s²) are never a transient (a smooth rail: the reference is ~0)."""


@dataclass(frozen=True)
class Transient:
    """A change whose window peaked at ``peak_m_per_s2``, against ``reference_m_per_s2``."""

    peak_m_per_s2: float
    reference_m_per_s2: float

    @property
    def ratio(self) -> float:
        """Peak over reference (inf on a reference of 0)."""
        return self.peak_m_per_s2 / self.reference_m_per_s2 if self.reference_m_per_s2 else (
            float('inf'))


class TransientWatch:
    """Per-step hub accelerations in, a :class:`Transient` out when a change's window closes
    above bound.

    Between changes a step costs one row write into a ring of the last :data:`HISTORY_S` (the
    1 kHz path); the peaks are taken only when a change comes and while its window is open.
    """

    def __init__(self, *, step_s: float, wheels: int = 8) -> None:
        """``step_s``: the output step (s) the accelerations come at, ``wheels`` per step."""
        self._step_s = step_s
        self._history = np.zeros((max(1, int(round(HISTORY_S / step_s))), wheels))
        self._next = 0       # ring position of the next row
        self._reference = 0.0
        self._peak = 0.0
        self._left = 0       # steps of the open window still to come

    def change(self, ramp_s: float) -> None:
        """A change takes effect now, spread over ``ramp_s``; (re)open the window."""
        if not self._left:  # a change inside an open window extends it, same reference
            self._reference = float(np.abs(self._history).max())
            self._peak = 0.0
        self._left = int(round((ramp_s + SETTLE_S) / self._step_s))

    def observe(self, hub_acceleration_m_per_s2: np.ndarray) -> Transient | None:
        """Feed one step's hub accelerations (m/s²); a Transient when a window closes above
        ``max(TRANSIENT_FACTOR × reference, FLOOR_M_PER_S2)``."""
        if not self._left:
            self._history[self._next] = hub_acceleration_m_per_s2
            self._next = (self._next + 1) % len(self._history)
            return None
        self._peak = max(self._peak, float(np.abs(hub_acceleration_m_per_s2).max()))
        self._left -= 1
        if self._left or self._peak <= max(TRANSIENT_FACTOR * self._reference, FLOOR_M_PER_S2):
            return None
        return Transient(self._peak, self._reference)
