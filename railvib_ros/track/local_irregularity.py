"""What the local irregularities share: rail defects (:mod:`railvib_ros.track.defects`) and
wheel flats (:mod:`railvib_ros.model.wheel_flats`) — the cosine dip, the check of a position
and the one-line text form in which the nodes' parameters give them (no ROS)."""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from railvib_ros.errors import ParameterRangeError

__all__ = ['cosine_dip', 'finite_number', 'text_values']


def finite_number(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`ParameterRangeError` naming ``name``
    unless it is a finite number (of any sign)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ParameterRangeError(f'{name} must be a finite number (got {value!r})')
    return float(value)


def cosine_dip(s_m: np.ndarray, depth_m: float, length_m: float) -> np.ndarray:
    """−(d/2)·(1 − cos(2π·s/L)) for 0 ≤ s ≤ L, else 0 (m): a dip of ``depth_m`` over
    ``length_m`` from s = 0."""
    inside = (s_m >= 0.0) & (s_m <= length_m)
    return np.where(inside, -0.5 * depth_m * (1.0 - np.cos(2.0 * np.pi * s_m / length_m)), 0.0)


def text_values(text: str, *, words: Sequence[str]) -> tuple[str, dict[str, Any]]:
    """``"head key=value …"`` → (head, values): numbers, but ``words`` are the keys that stay
    strings.

    Raises:
        ParameterRangeError: a field not ``key=value``, or a value that is not a number.
    """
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
