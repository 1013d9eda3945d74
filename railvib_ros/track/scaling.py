"""How the profile amplitude is set, and the expected largest peak it is set by."""
from __future__ import annotations

import enum
import math

from railvib_ros.errors import ParameterRangeError

__all__ = ['EULER_GAMMA', 'expected_peak_factor', 'ScalingMode']

EULER_GAMMA = 0.5772156649015329


class ScalingMode(str, enum.Enum):
    """How the profile amplitude is set (the ``scaling`` key of ``config/track.yaml``)."""

    NONE = 'none'  # the spectrum's own level
    RMS = 'rms'    # expected RMS of each rail = target
    PEAK = 'peak'  # expected largest peak of each rail over a reference length = target


def expected_peak_factor(zero_upcrossings: float) -> float:
    """Expected largest peak / σ of a stationary Gaussian process over N zero up-crossings.

    Davenport's asymptotic formula √(2 ln N) + γ/√(2 ln N) (γ = Euler's constant).

    Raises:
        ParameterRangeError: for N < 10 (the formula is meaningless for so few cycles).
    """
    if not math.isfinite(zero_upcrossings) or zero_upcrossings < 10.0:
        raise ParameterRangeError(
            f'peak scaling needs at least 10 zero up-crossings over the reference length (got '
            f'{zero_upcrossings:.3g}); use a longer peak_reference_length_m or rms scaling')
    root = math.sqrt(2.0 * math.log(zero_upcrossings))
    return root + EULER_GAMMA / root
