"""Wheel flats: defects of the wheel as vertical irregularities under it (m, up positive).

A wheel flat is a function of the distance the wheel has rolled, periodic with its
circumference; it is added to the rail heights under its wheel (rail defects:
:mod:`railvib_ros.track.defects`):

- :class:`WheelFlat` — a wheel flat of length L on a wheel of radius R, acting once a turn
  over 0 ≤ s − s_0 ≤ L (s the distance rolled), of one of two shapes (``shape``):

  - ``fresh`` (the default): the flat as it is cut, a chord of length L. The irregularity is
    the gap between the wheel's circle and the chord,
    −(√(R² − (s − s_0 − L/2)²) − √(R² − L²/4)), so its depth is the chord's sagitta
    d = R − √(R² − L²/4) ≈ L²/(8·R). The length is the one measured on a new flat.
  - ``rounded``: the worn (haversine) flat of Newton & Clark (1979), "An investigation into
    the dynamic effects on the track of wheelflats on railway vehicles", J. Mech. Eng. Sci.
    21(4), 287-297: −(d/2)·(1 − cos(2π·(s − s_0)/L)); d is ``depth_m`` or, when none is
    given, L²/(16·R): the depth of a fresh flat of length L/√2 worn round to length L (a
    rounded flat is longer than the fresh one it came from, at the same depth).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from railvib_ros.config import finite_positive
from railvib_ros.errors import ParameterRangeError
from railvib_ros.track.local_irregularity import cosine_dip, finite_number, text_values

__all__ = ['FLAT_SHAPES', 'WheelFlat', 'wheel_flat_from_text', 'wheel_flat_heights']


FLAT_SHAPES = ('fresh', 'rounded')
"""Shapes of :class:`WheelFlat` (the module docstring)."""


@dataclass(frozen=True)
class WheelFlat:
    """A wheel flat of ``length_m`` and ``shape`` on ``wheel``, first met ``start_m`` into the
    run (see the module docstring): ``fresh`` (a chord; its depth is the sagitta) or
    ``rounded`` (haversine, of ``depth_m``; 0 = L²/(16·R))."""

    wheel: str
    length_m: float
    wheel_radius_m: float
    depth_m: float = 0.0
    start_m: float = 0.0
    shape: str = 'fresh'

    def __post_init__(self) -> None:
        finite_positive('length_m', self.length_m)
        finite_positive('wheel_radius_m', self.wheel_radius_m)
        finite_number('start_m', self.start_m)
        if self.shape not in FLAT_SHAPES:
            raise ParameterRangeError(f'shape must be one of {", ".join(FLAT_SHAPES)} '
                                      f'(got {self.shape!r})')
        if self.depth_m < 0.0 or not math.isfinite(self.depth_m):
            raise ParameterRangeError(f'depth_m must be >= 0 (got {self.depth_m!r})')
        if self.depth_m and self.shape == 'fresh':
            raise ParameterRangeError('a fresh flat\'s depth follows from its length (the '
                                      'chord\'s sagitta): give shape=rounded with depth_m')
        if self.length_m >= self.circumference_m / 2:
            raise ParameterRangeError(f'a flat of {self.length_m:g} m is longer than half '
                                      f'the wheel circumference ({self.circumference_m:.3g} m)')

    @property
    def circumference_m(self) -> float:
        """2πR (m)."""
        return 2.0 * math.pi * self.wheel_radius_m

    @property
    def effective_depth_m(self) -> float:
        """The depth (m): a fresh flat's sagitta R − √(R² − L²/4); a rounded flat's
        ``depth_m`` or L²/(16·R)."""
        radius, length = self.wheel_radius_m, self.length_m
        if self.shape == 'fresh':
            return radius - math.sqrt(radius ** 2 - length ** 2 / 4.0)
        return self.depth_m or length ** 2 / (16.0 * radius)

    def heights(self, rolled_m: np.ndarray) -> np.ndarray:
        """The flat's irregularity (m) after the wheel rolled ``rolled_m``."""
        turn = np.mod(np.asarray(rolled_m, dtype=float) - self.start_m, self.circumference_m)
        if self.shape == 'rounded':
            return cosine_dip(turn, self.effective_depth_m, self.length_m)
        radius, half = self.wheel_radius_m, self.length_m / 2.0
        offset = np.clip(turn - half, -half, half)  # from the chord's middle
        gap = np.sqrt(radius ** 2 - offset ** 2) - math.sqrt(radius ** 2 - half ** 2)
        return np.where(turn <= self.length_m, -gap, 0.0)


def wheel_flat_from_text(text: str, *, wheel_radius_m: float,
                         wheel_names: Sequence[str]) -> WheelFlat:
    """A flat from ``"axle1_left length_m=0.05 start_m=2.0"`` (a fresh flat) or
    ``"axle1_left length_m=0.07 shape=rounded depth_m=0.0004"`` (start, shape and a rounded
    flat's depth optional) on one of ``wheel_names``, of radius ``wheel_radius_m``.

    Raises:
        ParameterRangeError: text not of that form, an unknown wheel, a missing, unknown or
            out-of-range key.
    """
    wheel, values = text_values(text, words=('shape',))
    if wheel not in wheel_names:
        raise ParameterRangeError(f'wheel flat on {wheel!r}: wheels are '
                                  f'{", ".join(wheel_names)}')
    try:
        return WheelFlat(wheel=wheel, wheel_radius_m=wheel_radius_m, **values)
    except TypeError as exc:
        raise ParameterRangeError(f'wheel flat {text!r}: '
                                  f'{str(exc).split(".__init__() ")[-1]}') from None


def wheel_flat_heights(flats: Sequence[WheelFlat], wheel_names: Sequence[str],
                       rolled_m: np.ndarray) -> np.ndarray:
    """(N, wheels) irregularity (m) of ``flats`` after the vehicle rolled ``rolled_m`` (N,)
    (every wheel rolls the same distance), columns in ``wheel_names`` order.

    Raises:
        ParameterRangeError: a flat on a wheel not in ``wheel_names``.
    """
    rolled = np.asarray(rolled_m, dtype=float)
    heights = np.zeros((rolled.size, len(wheel_names)))
    for flat in flats:
        if flat.wheel not in wheel_names:
            raise ParameterRangeError(f'wheel flat on {flat.wheel!r}: wheels are '
                                      f'{", ".join(wheel_names)}')
        heights[:, list(wheel_names).index(flat.wheel)] += flat.heights(rolled)
    return heights
