"""A band of spatial frequencies of the rail profile, and the sampling that can carry it."""
from __future__ import annotations

import math
from dataclasses import dataclass

from railvib_ros.config import finite_positive
from railvib_ros.errors import BandError

__all__ = ['Band', 'check_nyquist']


@dataclass(frozen=True)
class Band:
    """A band of spatial angular frequencies [low, high] in rad/m (0 < low < high)."""

    low_rad_per_m: float
    high_rad_per_m: float

    def __post_init__(self) -> None:
        """Refuse an empty, inverted or non-finite band.

        Raises:
            BandError: unless 0 < low < high < ∞.
        """
        low, high = self.low_rad_per_m, self.high_rad_per_m
        if not (math.isfinite(low) and math.isfinite(high)) or low <= 0.0:
            raise BandError(f'band edges must be finite and > 0 (got {low!r}, {high!r} rad/m)')
        if high <= low:
            raise BandError(f'band is empty or inverted: high edge {high:g} rad/m <= low edge '
                            f'{low:g} rad/m (give [low, high] with low < high)')

    @classmethod
    def from_wavelengths_m(cls, shortest_m: float, longest_m: float) -> Band:
        """Band covering wavelengths ``shortest_m``..``longest_m`` (m).

        Raises:
            BandError: for non-positive, equal or inverted wavelengths.
        """
        if not (math.isfinite(shortest_m) and math.isfinite(longest_m)) \
                or shortest_m <= 0.0 or longest_m <= 0.0:
            raise BandError(f'wavelengths must be finite and > 0 m (got {shortest_m!r}, '
                            f'{longest_m!r})')
        if longest_m <= shortest_m:
            raise BandError(f'wavelength band is empty or inverted: longest {longest_m:g} m <= '
                            f'shortest {shortest_m:g} m (give [shortest, longest])')
        return cls(2.0 * math.pi / longest_m, 2.0 * math.pi / shortest_m)

    @classmethod
    def from_frequencies_hz(cls, low_hz: float, high_hz: float, speed_m_per_s: float) -> Band:
        """Band of temporal frequencies ``low_hz``..``high_hz`` seen at ``speed_m_per_s``.

        Ω = 2π·f/v.

        Raises:
            BandError: for non-positive, equal or inverted frequencies.
            ParameterRangeError: for a non-positive speed.
        """
        speed = finite_positive('speed_m_per_s', speed_m_per_s)
        if not (math.isfinite(low_hz) and math.isfinite(high_hz)) or low_hz <= 0.0:
            raise BandError(f'band frequencies must be finite and > 0 Hz (got {low_hz!r}, '
                            f'{high_hz!r})')
        if high_hz <= low_hz:
            raise BandError(f'frequency band is empty or inverted: high {high_hz:g} Hz <= '
                            f'low {low_hz:g} Hz (give [low, high])')
        return cls(2.0 * math.pi * low_hz / speed, 2.0 * math.pi * high_hz / speed)

    @property
    def wavelengths_m(self) -> tuple[float, float]:
        """(shortest, longest) wavelength in m."""
        return 2.0 * math.pi / self.high_rad_per_m, 2.0 * math.pi / self.low_rad_per_m

    def frequencies_hz(self, speed_m_per_s: float) -> tuple[float, float]:
        """(low, high) temporal frequency in Hz at ``speed_m_per_s``.

        Raises:
            ParameterRangeError: for a non-positive speed.
        """
        speed = finite_positive('speed_m_per_s', speed_m_per_s)
        return (self.low_rad_per_m * speed / (2.0 * math.pi),
                self.high_rad_per_m * speed / (2.0 * math.pi))


def check_nyquist(band: Band, speed_m_per_s: float, sample_rate_hz: float) -> None:
    """Refuse a band whose upper edge is at or above the Nyquist frequency of the sampling.

    Raises:
        ParameterRangeError: for a non-positive speed or rate.
        BandError: if f_high = Ω_high·v/2π >= rate/2, saying which rate would work.
    """
    speed = finite_positive('speed_m_per_s', speed_m_per_s)
    rate = finite_positive('sample_rate_hz', sample_rate_hz)
    high_hz = band.frequencies_hz(speed)[1]
    if high_hz >= rate / 2.0 * (1.0 - 1e-12):  # tolerate the Hz -> rad/m -> Hz round trip
        raise BandError(
            f'band upper edge {high_hz:.6g} Hz (at {speed:g} m/s) is at or above the Nyquist '
            f'frequency {rate / 2.0:g} Hz of {rate:g} Hz sampling; use a sample rate above '
            f'{2.0 * high_hz:.6g} Hz (e.g. simulator sub-steps) or a lower band')
