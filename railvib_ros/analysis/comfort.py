"""Car-body ride comfort from floor vertical accelerations: Sperling Wz and ISO 2631-1 Wk.

**Sperling ride index (vertical)**, as in GB 5599 / UIC 513 practice:

    W_i = 0.896·(A_i³·F(f_i)/f_i)^{1/10},  A_i in cm/s² (peak amplitude of the harmonic at
    f_i in Hz), and the total Wz = (Σ W_i^10)^{1/10},

with the vertical frequency correction F(f) = 0.325·f² (0.5–5.9 Hz), 400/f² (5.9–20 Hz),
1 (above 20 Hz). (0.896 with A in cm/s² equals the 7.08 of the form with A in g.) The
harmonics A_i are the one-sided amplitude spectrum of the whole mean-removed record
(rectangular window, bins 0.5–40 Hz); Wz therefore depends on the record length through the
bin width, as every spectral Sperling implementation does: compare runs of equal duration.
Wz < 2.5 is "very good", 2.5–2.75 "good", 2.75–3.0 "acceptable" for passenger cars.

**ISO 2631-1:1997 frequency-weighted RMS a_w** with the Wk weighting (vertical, seated), the
product of the Annex A analogue filters (p = j·2πf):

- band limiting: high-pass 2nd-order Butterworth at f1 = 0.4 Hz, low-pass at f2 = 100 Hz;
- acceleration–velocity transition: (1 + p/ω3)/(1 + p/(Q4·ω4) + (p/ω4)²), f3 = f4 = 12.5 Hz,
  Q4 = 0.63;
- upward step: (1 + p/(Q5·ω5) + (p/ω5)²)/(1 + p/(Q6·ω6) + (p/ω6)²)·(ω5/ω6)², f5 = 2.37 Hz,
  Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91.

The weighting is applied in the frequency domain (rfft of the record × H at each bin, exact
magnitude and phase, no bilinear-transform warping; circular, so the record should start and
end near rest or be long against 1/0.4 Hz).
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
import scipy.fft

from railvib_ros.errors import ParameterRangeError
from railvib_ros.model.outputs import FLOOR_POINT_NAMES

__all__ = ['comfort_columns', 'COMFORT_COLUMNS', 'comfort_metrics', 'COMFORT_METRICS',
           'iso2631_awk', 'iso2631_weighted', 'iso2631_wk_response', 'ISO_WK', 'SPERLING_BAND_HZ',
           'sperling_single', 'sperling_vertical_correction', 'sperling_wz']

SPERLING_BAND_HZ = (0.5, 40.0)
ISO_WK = {'f1_hz': 0.4, 'f2_hz': 100.0, 'f3_hz': 12.5, 'f4_hz': 12.5, 'q4': 0.63,
          'f5_hz': 2.37, 'q5': 0.91, 'f6_hz': 3.35, 'q6': 0.91}


def _columns(values: np.ndarray, step_s: float) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] < 2:
        raise ParameterRangeError(f'need an (N,) or (N, columns) record with N >= 2, '
                                  f'got shape {array.shape}')
    if not np.all(np.isfinite(array)) or not step_s > 0:
        raise ParameterRangeError('record must be finite and step_s > 0 s')
    return array


def sperling_vertical_correction(frequency_hz: np.ndarray | float) -> np.ndarray:
    """Sperling's vertical frequency correction F(f) (dimensionless; 0 below 0.5 Hz)."""
    f = np.asarray(frequency_hz, dtype=float)
    return np.where(f < 0.5, 0.0,
                    np.where(f <= 5.9, 0.325 * f ** 2,
                             np.where(f <= 20.0, 400.0 / np.maximum(f, 1e-300) ** 2, 1.0)))


def sperling_single(amplitude_m_per_s2: float, frequency_hz: float) -> float:
    """Sperling index of one harmonic of peak amplitude ``amplitude_m_per_s2`` at f (Hz)."""
    amplitude_cm = 100.0 * abs(amplitude_m_per_s2)
    correction = float(sperling_vertical_correction(frequency_hz))
    return float(0.896 * (amplitude_cm ** 3 * correction / frequency_hz) ** 0.1)


def sperling_wz(accel_m_per_s2: np.ndarray, *, step_s: float,
                band_hz: tuple[float, float] = SPERLING_BAND_HZ) -> np.ndarray:
    """Vertical Sperling ride index Wz per column of (N, columns) floor accelerations (m/s²).

    Raises:
        ParameterRangeError: record shorter than 2 samples, non-finite, or step <= 0.
    """
    a = _columns(accel_m_per_s2, step_s)
    return _sperling_of(_spectrum(a), a.shape[0], step_s, band_hz)


def _spectrum(a: np.ndarray) -> np.ndarray:
    """The rfft (columns, N//2 + 1) of an (N, columns) record, a row per column (along
    contiguous rows: ~2× faster than along the columns)."""
    return scipy.fft.rfft(np.ascontiguousarray(a.T), axis=1)


def _sperling_of(spectrum: np.ndarray, count: int, step_s: float,
                 band_hz: tuple[float, float]) -> np.ndarray:
    frequency = scipy.fft.rfftfreq(count, step_s)
    # the mean is the 0 Hz bin, which no band holds: the record's mean is removed
    inside = (frequency >= band_hz[0]) & (frequency <= band_hz[1]) & (frequency > 0)
    f = frequency[inside]
    amplitude_cm = 100.0 * 2.0 * np.abs(spectrum[:, inside]) / count  # one-sided peak amplitude
    terms = 0.896 ** 10 * amplitude_cm ** 3 * sperling_vertical_correction(f) / f
    return np.sum(terms, axis=1) ** 0.1


def iso2631_wk_response(frequency_hz: np.ndarray | float) -> np.ndarray:
    """Complex Wk weighting H(j2πf) of ISO 2631-1:1997 Annex A (|H| is the weighting factor).

    At f = 0 the response is 0 (the band-limiting high-pass).
    """
    f = np.asarray(frequency_hz, dtype=float)
    p = 2j * np.pi * f
    w = {key: 2.0 * np.pi * value for key, value in ISO_WK.items() if key.endswith('_hz')}
    k = ISO_WK
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(f > 0, w['f1_hz'] / np.where(f > 0, p, 1.0), 0.0)
        high_pass = np.where(f > 0, 1.0 / (1.0 + np.sqrt(2.0) * ratio + ratio ** 2), 0.0)
    low_pass = 1.0 / (1.0 + np.sqrt(2.0) * p / w['f2_hz'] + (p / w['f2_hz']) ** 2)
    transition = (1.0 + p / w['f3_hz']) / (1.0 + p / (k['q4'] * w['f4_hz'])
                                           + (p / w['f4_hz']) ** 2)
    step = ((1.0 + p / (k['q5'] * w['f5_hz']) + (p / w['f5_hz']) ** 2)
            / (1.0 + p / (k['q6'] * w['f6_hz']) + (p / w['f6_hz']) ** 2)
            * (w['f5_hz'] / w['f6_hz']) ** 2)
    return high_pass * low_pass * transition * step


def iso2631_weighted(accel_m_per_s2: np.ndarray, *, step_s: float) -> np.ndarray:
    """Wk-weighted time history (N, columns) of (N, columns) accelerations (m/s²).

    Raises:
        ParameterRangeError: as :func:`sperling_wz`.
    """
    a = _columns(accel_m_per_s2, step_s)
    count = a.shape[0]
    response = iso2631_wk_response(scipy.fft.rfftfreq(count, step_s))
    return scipy.fft.irfft(scipy.fft.rfft(a, axis=0) * response[:, None], n=count, axis=0)


def iso2631_awk(accel_m_per_s2: np.ndarray, *, step_s: float) -> np.ndarray:
    """ISO 2631-1 Wk-weighted RMS acceleration a_w (m/s²) per column.

    The RMS of :func:`iso2631_weighted`, from its spectrum by Parseval's theorem (no inverse
    transform): mean(w²) = (W_0² + 2·Σ|W_k|² + W_{N/2}²)/N², the last term only for even N and
    with the real part that the inverse real transform keeps.

    Raises:
        ParameterRangeError: as :func:`sperling_wz`.
    """
    a = _columns(accel_m_per_s2, step_s)
    return _awk_of(_spectrum(a), a.shape[0], step_s)


def _awk_of(spectrum: np.ndarray, count: int, step_s: float) -> np.ndarray:
    weighted = spectrum * iso2631_wk_response(scipy.fft.rfftfreq(count, step_s))
    power = 2.0 * np.sum(np.abs(weighted[:, 1:]) ** 2, axis=1) + weighted[:, 0].real ** 2
    if count % 2 == 0:   # the Nyquist bin is there once, real
        power += weighted[:, -1].real ** 2 - 2.0 * np.abs(weighted[:, -1]) ** 2
    return np.sqrt(power) / count


def comfort_metrics(floor_accel_m_per_s2: np.ndarray, *, step_s: float) -> dict[str, np.ndarray]:
    """``sperling_wz`` and ``iso2631_awk_m_per_s2`` per floor point (column), from one
    spectrum."""
    a = _columns(floor_accel_m_per_s2, step_s)
    spectrum = _spectrum(a)
    return {'sperling_wz': _sperling_of(spectrum, a.shape[0], step_s, SPERLING_BAND_HZ),
            'iso2631_awk_m_per_s2': _awk_of(spectrum, a.shape[0], step_s)}


COMFORT_METRICS = ('sperling_wz', 'iso2631_awk_m_per_s2')
COMFORT_COLUMNS: tuple[str, ...] = tuple(
    f'{name}_{point}' for point in FLOOR_POINT_NAMES for name in COMFORT_METRICS)
"""CSV columns of :func:`comfort_columns`: each comfort metric per car floor point."""


def comfort_columns(comfort: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The per-point arrays of :func:`comfort_metrics` keyed by COMFORT_COLUMNS."""
    return {f'{name}_{point}': float(comfort[name][index])
            for index, point in enumerate(FLOOR_POINT_NAMES) for name in COMFORT_METRICS}
