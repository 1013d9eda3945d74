"""The rail between its samples: how a sampled irregularity becomes a continuous input.

The model is driven by a rail height r(t) that exists between the samples of the stream, and
what the hubs do depends on it: under the 1.5e9 N/m contact spring a rail held piecewise linear
kinks at every sample and kicks the ~370 Hz hub modes, so that the hub accelerations read at
the samples are (ωh/2)·cot(ωh/2) of the truth at low frequency — 0.52 at ω = 2π·373 Hz,
h = 1 ms. A smooth reconstruction removes that error.

Each reconstruction writes the rail over the interval from sample i to sample i + 1 as a
polynomial in the local time s ∈ [0, 1],

    r(i + s) = Σ_p s^p · Σ_o coefficients[o + history, p] · r_{i+o},  o = −history … lookahead + 1,

so it is a fixed linear map of a window of samples, which the integrators fold into their
one-step matrices (:mod:`railvib_ros.model.integrator`).

- ``linear``: first-order hold (the paper's scheme), window r_i, r_{i+1}.
- ``quintic_spline``: a quintic B-spline, C⁴ everywhere, r(t) = Σ_j c_j β₅(t − j), whose
  coefficients come from the samples through a symmetric 11-tap prefilter c_j = Σ_m a_m r_{j+m}.
  The exact cardinal spline needs an infinite (recursive, two-sided) prefilter; this FIR one
  is fitted by weighted least squares to its frequency response 1/sinc⁶(f/fs) up to
  0.27·fs, flat to fourth order at DC (constants and quadratics are reproduced, so the vehicle
  rests on a level rail). Unser, "Splines: a perfect fit for signal and image processing", IEEE
  Signal Processing Magazine 16(6), 1999, gives β₅, its sampled values [1, 26, 66, 26, 1]/120
  and the cardinal prefilter. Window r_{i−7} … r_{i+8}: a look-ahead of 7 samples beyond
  the end of the interval (7 ms on a 1 kHz stream, 0.7 ms at 10 kHz).
"""
from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.interpolate

__all__ = ['continuation', 'kernel', 'Reconstruction', 'ReconstructionKernel']

_QUINTIC_PREFILTER_HALF_WIDTH = 5       # taps a_{−5} … a_5
_QUINTIC_FIT_BAND = 0.27                # fraction of the sample rate fitted closely
_QUINTIC_FIT_WEIGHT_FLOOR = 0.003       # relative weight 1/(f/fs + floor): stress low f
_QUINTIC_FIT_WEIGHT_ABOVE = 1e-3        # weight between the band and the Nyquist frequency


class Reconstruction(str, enum.Enum):
    """How the rail is continued between its samples."""

    LINEAR = 'linear'                   # first-order hold (the paper's scheme)
    QUINTIC_SPLINE = 'quintic_spline'   # C⁴ quintic B-spline, 7 samples of look-ahead


@dataclass(frozen=True)
class ReconstructionKernel:
    """The linear map from a window of samples to the rail polynomial over one interval.

    Attributes:
        reconstruction: which reconstruction this is.
        history: samples needed before the interval's start sample.
        lookahead: samples needed after the interval's end sample.
        coefficients: (window, degree + 1): row o + history, column p is the weight of
            sample r_{i+o} in the coefficient of s^p (window = history + lookahead + 2).
    """

    reconstruction: Reconstruction
    history: int
    lookahead: int
    coefficients: np.ndarray

    @property
    def window(self) -> int:
        """Samples in the window of one interval."""
        return self.coefficients.shape[0]

    @property
    def degree(self) -> int:
        """Polynomial degree of the rail over one interval."""
        return self.coefficients.shape[1] - 1

    def weights_at(self, fraction: float | np.ndarray) -> np.ndarray:
        """Weights (…, window) of the window's samples in r(i + fraction), 0 ≤ fraction ≤ 1."""
        powers = np.asarray(fraction, dtype=float)[..., None] ** np.arange(self.degree + 1)
        return powers @ self.coefficients.T


@functools.cache
def kernel(reconstruction: Reconstruction | str) -> ReconstructionKernel:
    """The :class:`ReconstructionKernel` of ``reconstruction`` (built once, then cached)."""
    reconstruction = Reconstruction(reconstruction)
    if reconstruction is Reconstruction.LINEAR:
        return ReconstructionKernel(reconstruction, history=0, lookahead=0,
                                    coefficients=np.array([[1.0, -1.0], [0.0, 1.0]]))
    return _quintic_spline_kernel()


def quintic_prefilter() -> np.ndarray:
    """The prefilter taps a_{−5} … a_5 (symmetric), see the module docstring.

    Weighted least squares of A(ω) = a0 + 2 Σ a_m cos mω against 1/sinc⁶(ω/2π), subject to
    A = 1 + ω²/4 + ω⁴/30 + O(ω⁶) (the target's Taylor series): exact at DC and flat to
    fourth order, so constants and quadratics are reproduced and slow rail content is exact.
    """
    half = _QUINTIC_PREFILTER_HALF_WIDTH
    frequency = np.linspace(0.0, 0.5, 4001)             # f / fs
    target = 1.0 / np.sinc(frequency) ** 6              # cardinal quintic prefilter response
    weight = np.where(frequency <= _QUINTIC_FIT_BAND,
                      1.0 / (frequency + _QUINTIC_FIT_WEIGHT_FLOOR), _QUINTIC_FIT_WEIGHT_ABOVE)
    omega = 2.0 * np.pi * frequency
    taps = np.arange(half + 1)
    basis = np.where(taps == 0, 1.0, 2.0) * np.cos(np.outer(omega, taps))   # unknowns a0 … a_h
    design = basis * (weight / target)[:, None]
    # Taylor coefficients of A at ω = 0 for ω⁰, ω², ω⁴, and the target's 1, 1/4, 1/30
    taylor = np.array([np.where(taps == 0, 1.0, 2.0) * (-1.0) ** j * taps ** (2 * j)
                       / math.factorial(2 * j) for j in range(3)])
    taylor[1:, 0] = 0.0
    series = np.array([1.0, 0.25, 1.0 / 30.0])
    system = np.block([[design.T @ design, taylor.T], [taylor, np.zeros((3, 3))]])
    solution = np.linalg.solve(system, np.concatenate([design.T @ weight, series]))
    one_sided = solution[:half + 1]
    return np.concatenate([one_sided[:0:-1], one_sided])


def _quintic_spline_kernel() -> ReconstructionKernel:
    taps = quintic_prefilter()
    half = _QUINTIC_PREFILTER_HALF_WIDTH
    beta5 = scipy.interpolate.BSpline.basis_element(np.arange(-3.0, 4.0), extrapolate=False)
    local = np.linspace(0.0, 1.0, 13)
    # on s ∈ [0, 1] the B-splines centred at j' = −2 … 3 (relative to the start) are non-zero
    pieces = {shift: np.polynomial.polynomial.polyfit(local, np.nan_to_num(beta5(local - shift)),
                                                      5)
              for shift in range(-2, 4)}
    history = 2 + half
    lookahead = 2 + half
    coefficients = np.zeros((history + lookahead + 2, 6))
    for shift, piece in pieces.items():
        for tap_index, tap in enumerate(taps):
            offset = shift + tap_index - half        # sample r_{i+offset} feeds c_{i+shift}
            coefficients[offset + history] += tap * piece
    return ReconstructionKernel(Reconstruction.QUINTIC_SPLINE, history=history,
                                lookahead=lookahead, coefficients=coefficients)


def continuation(samples: np.ndarray, count: int) -> np.ndarray:
    """``count`` samples past the end of ``samples`` (N, …): the cubic through the last four.

    What the last steps of a finite run see in place of the look-ahead that does not exist: a
    smooth continuation of the rail (a held value would stop a sloping rail within the
    look-ahead and kick the hub modes). Fewer than four samples are continued level.
    """
    samples = np.asarray(samples, dtype=float)
    if len(samples) < 4:
        return np.repeat(samples[-1:], count, axis=0)
    # Lagrange weights of the nodes −3 … 0 at the points 1 … count
    ahead = np.arange(1, count + 1, dtype=float)[:, None]
    nodes = np.arange(-3.0, 1.0)
    weights = np.ones((count, 4))
    for j, node in enumerate(nodes):
        for other in np.delete(nodes, j):
            weights[:, j] *= (ahead[:, 0] - other) / (node - other)
    return np.tensordot(weights, samples[-4:], axes=(1, 0))
