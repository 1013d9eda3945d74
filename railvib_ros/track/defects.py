"""Local defects of the rail as vertical irregularities (m, up positive; no ROS).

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

Wheel flats, defects of the wheel periodic with its circumference, are
:mod:`railvib_ros.model.wheel_flats`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence, Union

import numpy as np

from railvib_ros.config import finite_positive
from railvib_ros.errors import ParameterRangeError
from railvib_ros.track.local_irregularity import cosine_dip, finite_number, text_values

__all__ = ['DEFECT_KINDS', 'defect_from_mapping', 'defect_from_text', 'DippedJoint',
           'IsolatedDip', 'rail_defect_heights', 'RailDefect', 'RAILS']

RAILS = ('both', 'left', 'right')
"""Which rail a rail-side defect lies on."""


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
        finite_number('position_m', self.position_m)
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
        finite_number('position_m', self.position_m)
        finite_positive('depth_m', self.depth_m)
        finite_positive('length_m', self.length_m)
        _rail(self.rail)

    @property
    def extent_m(self) -> tuple[float, float]:
        """First and last track position the defect changes (m)."""
        return self.position_m, self.position_m + self.length_m

    def heights(self, x_m: np.ndarray) -> np.ndarray:
        """z(x) (m) at track positions ``x_m``."""
        return cosine_dip(x_m - self.position_m, self.depth_m, self.length_m)


RailDefect = Union[DippedJoint, IsolatedDip]
DEFECT_KINDS: dict[str, type] = {'dipped_joint': DippedJoint, 'dip': IsolatedDip}
"""The ``kind`` of a rail defect in ``config/track.yaml`` and in the generator's parameter."""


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


def defect_from_text(text: str) -> RailDefect:
    """A rail defect from ``"dipped_joint position_m=120 total_angle_rad=0.01 length_m=2"``
    (the keys of :func:`defect_from_mapping`; ``rail=left`` for one rail).

    Raises:
        ParameterRangeError: as :func:`defect_from_mapping`, or text not of that form.
    """
    kind, values = text_values(text, words=('rail',))
    return defect_from_mapping({'kind': kind, **values})
