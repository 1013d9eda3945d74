"""Local defects of rail and wheel as vertical irregularities (m, up positive; no ROS).

Rail-side defects are functions of the track position x and are added to the random profile
(:class:`~railvib_ros.track.synthesis.RailProfileSynthesizer`), on one rail or both:

- :class:`DippedJoint` — the dipped rail joint of Jenkins et al. (1974), "The effect of track
  and vehicle parameters on wheel/rail vertical dynamic forces", Railway Engineering Journal
  3(1), 2-16: the two rail ends dip linearly towards the joint, a "V" of total angle 2α
  (``total_angle_rad``) over ``length_m``, depth α·L/2 at the joint (α = total angle / 2 is
  the slope of each half):

      z(x) = −α·(L/2 − |x − x_j|)   for |x − x_j| ≤ L/2,   else 0.

  A wheel running through it meets a step of 2α·v in the vertical velocity of the rail at the
  joint, which excites the P1 and P2 forces of that paper.
- :class:`IsolatedDip` — a squat, a weld dip or any short isolated dip: the cosine dip of depth
  d over length L used for local irregularities in Zhai, "Vehicle-Track Coupled Dynamics:
  Theory and Applications" (Springer, 2020), ch. 2,

      z(x) = −(d/2)·(1 − cos(2π·(x − x_0)/L))   for 0 ≤ x − x_0 ≤ L.

Wheel-side defects are functions of the distance the wheel has rolled, periodic with its
circumference:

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
from typing import Any, Mapping, Sequence, Union

import numpy as np

from railvib_ros.config import finite_positive
from railvib_ros.errors import ParameterRangeError

__all__ = ['DEFECT_KINDS', 'defect_from_mapping', 'defect_from_text', 'DippedJoint',
           'FLAT_SHAPES', 'IsolatedDip', 'rail_defect_heights', 'RailDefect', 'RAILS', 'WheelFlat',
           'wheel_flat_from_text', 'wheel_flat_heights']

RAILS = ('both', 'left', 'right')
"""Which rail a rail-side defect lies on."""


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ParameterRangeError(f'{name} must be a finite number (got {value!r})')
    return float(value)


def _rail(value: str) -> str:
    if value not in RAILS:
        raise ParameterRangeError(f'rail must be one of {", ".join(RAILS)} (got {value!r})')
    return value


@dataclass(frozen=True)
class DippedJoint:
    """A dipped rail joint at ``position_m``: a V of ``total_angle_rad`` (2α) over
    ``length_m``, on ``rail`` (see the module docstring)."""

    position_m: float
    total_angle_rad: float
    length_m: float
    rail: str = 'both'

    def __post_init__(self) -> None:
        _finite('position_m', self.position_m)
        finite_positive('total_angle_rad', self.total_angle_rad)
        finite_positive('length_m', self.length_m)
        _rail(self.rail)
        if self.total_angle_rad > 0.1:
            raise ParameterRangeError(f'total_angle_rad {self.total_angle_rad:g} is not a '
                                      'small angle (real joints: 0.005-0.05 rad)')

    @property
    def depth_m(self) -> float:
        """Depth at the joint, α·L/2 (m)."""
        return 0.25 * self.total_angle_rad * self.length_m

    @property
    def extent_m(self) -> tuple[float, float]:
        """First and last track position the defect changes (m)."""
        return self.position_m - self.length_m / 2, self.position_m + self.length_m / 2

    def heights(self, x_m: np.ndarray) -> np.ndarray:
        """z(x) (m) at track positions ``x_m``."""
        slope = self.total_angle_rad / 2
        return -slope * np.maximum(0.0, self.length_m / 2 - np.abs(x_m - self.position_m))


@dataclass(frozen=True)
class IsolatedDip:
    """A cosine dip (squat, weld dip) of ``depth_m`` over ``length_m`` from ``position_m``."""

    position_m: float
    depth_m: float
    length_m: float
    rail: str = 'both'

    def __post_init__(self) -> None:
        _finite('position_m', self.position_m)
        finite_positive('depth_m', self.depth_m)
        finite_positive('length_m', self.length_m)
        _rail(self.rail)

    @property
    def extent_m(self) -> tuple[float, float]:
        """First and last track position the defect changes (m)."""
        return self.position_m, self.position_m + self.length_m

    def heights(self, x_m: np.ndarray) -> np.ndarray:
        """z(x) (m) at track positions ``x_m``."""
        return _cosine_dip(x_m - self.position_m, self.depth_m, self.length_m)


RailDefect = Union[DippedJoint, IsolatedDip]
DEFECT_KINDS: dict[str, type] = {'dipped_joint': DippedJoint, 'dip': IsolatedDip}
"""The ``kind`` of a rail defect in ``config/track.yaml`` and in the generator's parameter."""


def _cosine_dip(s_m: np.ndarray, depth_m: float, length_m: float) -> np.ndarray:
    inside = (s_m >= 0.0) & (s_m <= length_m)
    return np.where(inside, -0.5 * depth_m * (1.0 - np.cos(2.0 * np.pi * s_m / length_m)), 0.0)


def rail_defect_heights(defects: Sequence[RailDefect],
                        x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left and right rail heights (m) of ``defects`` at track positions ``x_m`` (any shape)."""
    x = np.asarray(x_m, dtype=float)
    left, right = np.zeros(x.shape), np.zeros(x.shape)
    for defect in defects:
        first, last = defect.extent_m
        if not (np.any(x >= first) and np.any(x <= last)):
            continue    # far from this block of samples
        heights = defect.heights(x)
        if defect.rail != 'right':
            left += heights
        if defect.rail != 'left':
            right += heights
    return left, right


def defect_from_mapping(data: Mapping[str, Any]) -> RailDefect:
    """A rail defect from ``{kind: dipped_joint, position_m: …, total_angle_rad: …,
    length_m: …, rail: both}`` or ``{kind: dip, position_m: …, depth_m: …, length_m: …}``.

    Raises:
        ParameterRangeError: unknown kind, a missing, unknown or out-of-range key.
    """
    values = dict(data)
    kind = values.pop('kind', None)
    if kind not in DEFECT_KINDS:
        raise ParameterRangeError(f'defect kind must be one of {", ".join(DEFECT_KINDS)} '
                                  f'(got {kind!r})')
    try:
        return DEFECT_KINDS[kind](**values)
    except TypeError as exc:  # a missing or unknown key
        raise ParameterRangeError(f'{kind}: {str(exc).split(".__init__() ")[-1]}') from None


def _text_values(text: str, *, words: Sequence[str]) -> tuple[str, dict[str, Any]]:
    """``"head key=value …"`` → (head, values); ``words`` are the keys that stay strings."""
    head, *pairs = text.split() or ['']
    values: dict[str, Any] = {}
    for pair in pairs:
        key, separator, value = pair.partition('=')
        if not separator:
            raise ParameterRangeError(f'{text!r}: expected key=value, got {pair!r}')
        try:
            values[key] = value if key in words else float(value)
        except ValueError:
            raise ParameterRangeError(f'{text!r}: {key} must be a number') from None
    return head, values


def defect_from_text(text: str) -> RailDefect:
    """A rail defect from ``"dipped_joint position_m=120 total_angle_rad=0.01 length_m=2"``
    (the keys of :func:`defect_from_mapping`; ``rail=left`` for one rail).

    Raises:
        ParameterRangeError: as :func:`defect_from_mapping`, or text not of that form.
    """
    kind, values = _text_values(text, words=('rail',))
    return defect_from_mapping({'kind': kind, **values})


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
        _finite('start_m', self.start_m)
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
            return _cosine_dip(turn, self.effective_depth_m, self.length_m)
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
    wheel, values = _text_values(text, words=('shape',))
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
