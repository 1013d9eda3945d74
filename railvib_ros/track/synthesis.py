"""Streamable synthesis of left/right rail vertical profiles from a track spectrum (no ROS).

The profile is a random-phase sum of cosines,

    z_v(x) = Σ_k a_k cos(Ω_k x + φ_k),   z_c(x) = Σ_k b_k cos(Ω_k x + ψ_k),
    z_L = s·(z_v + z_c/2),   z_R = s·(z_v − z_c/2)   (m),

with independent uniform phases φ_k, ψ_k (so z_v and z_c are independent), s the amplitude
scale factor and

- Ω_k: one frequency per logarithmically spaced bin of the band, placed at a uniformly random
  point inside its bin (jitter). The frequencies are incommensurate with probability one, so
  the sum has no period: it never repeats and has no seams, whatever the run length. Each
  component is a pure line; two stretches of track further apart than the coherence length
  2π/ΔΩ_k of the finest bins (ΔΩ_k = bin width) are decorrelated to the ~1/√M_eff level of a
  sum of M_eff incoherent lines (M_eff = (Σa²)²/Σa⁴), like two independent realisations.
- a_k = √(2·∫_bin S_v dΩ), b_k = √(2·∫_bin S_c dΩ) (8-point Gauss-Legendre per bin), so the
  variance Σ a_k²/2 equals ∫_band S_v dΩ exactly and the PSD averaged over any band wider than
  a few bins equals the target.

The profile is a deterministic function of (spectrum, band, component count, seed) and of the
position x alone, so it can be evaluated at any array of positions, in any chunking, with the
same result. :meth:`RailProfileSynthesizer.evaluate` evaluates arbitrary positions directly;
:meth:`RailProfileSynthesizer.evaluate_uniform` (evenly spaced positions, the streaming case)
multiplies a cached table of phasor steps exp(iΩ_k·j·Δx) by the block's start phasors
exp(iΩ_k·x0) — one complex matrix product per block for any number of start positions (the
axles of a vehicle), several times faster. Both agree to
~1e-15 relative (tested). Phases are computed as Ω·x in float64: at x = 1e6 m and Ω = 400 rad/m
the phase carries an absolute error ~1e-7 rad, negligible for the profile.
"""
from __future__ import annotations

import math
import warnings
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from railvib_ros.config import finite_positive
from railvib_ros.errors import ParameterRangeError
from railvib_ros.track.band import Band, check_nyquist
from railvib_ros.track.defects import rail_defect_heights, RailDefect
from railvib_ros.track.presets import TrackPreset
from railvib_ros.track.scaling import expected_peak_factor, ScalingMode
from railvib_ros.track.spectra import TrackSpectrum

__all__ = ['DEFAULT_COMPONENT_COUNT', 'RailProfileStream', 'RailProfileSynthesizer',
           'sample_positions_m', 'SpectrumValidityWarning']

DEFAULT_COMPONENT_COUNT = 800
"""Cosines per profile: ~35 per third octave over the FRA 1.5-300 m band (see docs)."""

_DIRECT_BLOCK = 1024       # positions per block of the direct evaluation (B×M temporaries)
_UNIFORM_BLOCK = 512       # rows of the cached phasor table of the uniform evaluation
# from this many samples per start the non-uniform FFT (finufft) is faster than the table
# (4 starts × 12 000 samples: 4 ms against 25 ms; × 120 000: 40 ms against 230 ms)
_NUFFT_MIN_SAMPLES = 4096
_NUFFT_TOLERANCE = 1e-14   # finufft's requested relative precision
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(8)


class SpectrumValidityWarning(UserWarning):
    """A synthesis band extends outside the wavelength range a spectrum is defined for."""


def sample_positions_m(start_m: float, count: int, speed_m_per_s: float,
                       rate_hz: float) -> NDArray[np.float64]:
    """Track positions x_n = start + n·v/rate (m) of ``count`` samples at ``rate_hz``.

    Computed from the integer index (no accumulated rounding), so consecutive chunks
    ``sample_positions_m(start + n0·v/rate, …)`` continue the same grid.

    Raises:
        ParameterRangeError: for a negative count, a non-finite start, non-positive speed/rate.
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise ParameterRangeError(f'count must be an integer >= 0 (got {count!r})')
    if not math.isfinite(start_m):
        raise ParameterRangeError(f'start_m must be finite (got {start_m!r})')
    step = (finite_positive('speed_m_per_s', speed_m_per_s)
            / finite_positive('rate_hz', rate_hz))
    return start_m + np.arange(int(count), dtype=float) * step


def _bin_integrals(psd: Callable[[NDArray[np.float64]], NDArray[np.float64]],
                   edges: NDArray[np.float64]) -> NDArray[np.float64]:
    """∫ S dΩ over each bin [edges[i], edges[i+1]] by 8-point Gauss-Legendre (m²)."""
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    nodes = mid[:, None] + half[:, None] * _GAUSS_NODES[None, :]
    values = np.asarray(psd(nodes), dtype=np.float64)
    return half * (values @ _GAUSS_WEIGHTS)


class RailProfileSynthesizer:
    """Seeded, streamable left/right rail vertical irregularity (m) at any track position.

    Evaluate with :meth:`evaluate` (arbitrary positions) or :meth:`evaluate_uniform` /
    :meth:`stream` (evenly spaced positions, faster). See the module docstring for the model.
    """

    def __init__(self, *, spectrum: TrackSpectrum, band: Band, seed: int,
                 component_count: int = DEFAULT_COMPONENT_COUNT,
                 speed_m_per_s: float | None = None, sample_rate_hz: float | None = None,
                 scaling: ScalingMode | str = ScalingMode.NONE,
                 scaling_target_m: float | None = None,
                 peak_reference_length_m: float | None = None,
                 fade_in_start_m: float = 0.0, fade_in_length_m: float = 0.0,
                 defects: Sequence[RailDefect] = ()) -> None:
        """Draw the components.

        Args:
            spectrum: vertical (and optional cross-level) PSD, e.g. from ``track_spectrum``.
            band: the synthesised band of Ω.
            seed: seed of the ``numpy.random.Generator`` (integer >= 0).
            component_count: number M of cosines per process (vertical, cross-level).
            speed_m_per_s, sample_rate_hz: if both given, the band is checked against the
                Nyquist frequency of that sampling.
            scaling: ``none``, ``rms`` (expected RMS of each rail = target) or ``peak``
                (expected largest peak of each rail over ``peak_reference_length_m`` = target,
                Davenport's formula with the zero up-crossing rate from the components).
            scaling_target_m: target RMS or peak (m); required for ``rms`` and ``peak``.
            peak_reference_length_m: reference length (m); required for ``peak``.
            fade_in_start_m, fade_in_length_m: the profile is 0 for x <= start and multiplied
                by the raised cosine (1 − cos(π(x − start)/L))/2 up to start + L (L = 0: none).
            defects: local rail defects (:mod:`railvib_ros.track.defects`) added to the
                profile, not faded in.

        Raises:
            ParameterRangeError: bad seed, count, speed, rate, scaling or fade-in arguments.
            BandError: band at or above the Nyquist frequency of the given sampling.

        Warns:
            SpectrumValidityWarning: the band leaves the spectrum's stated wavelength range.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ParameterRangeError(f'seed must be an integer >= 0 (got {seed!r})')
        if isinstance(component_count, bool) or not isinstance(component_count,
                                                               (int, np.integer)) \
                or not 1 <= component_count <= 100_000:
            raise ParameterRangeError(
                f'component_count must be an integer in [1, 100000] (got {component_count!r})')
        if (speed_m_per_s is None) != (sample_rate_hz is None):
            raise ParameterRangeError('give both speed_m_per_s and sample_rate_hz, or neither')
        if speed_m_per_s is not None and sample_rate_hz is not None:
            check_nyquist(band, speed_m_per_s, sample_rate_hz)
            self.speed_m_per_s: float | None = float(speed_m_per_s)
            self.sample_rate_hz: float | None = float(sample_rate_hz)
        else:
            self.speed_m_per_s = self.sample_rate_hz = None
        if not math.isfinite(fade_in_start_m):
            raise ParameterRangeError(f'fade_in_start_m must be finite (got {fade_in_start_m!r})')
        if not math.isfinite(fade_in_length_m) or fade_in_length_m < 0.0:
            raise ParameterRangeError(
                f'fade_in_length_m must be finite and >= 0 (got {fade_in_length_m!r})')
        try:
            mode = ScalingMode(scaling)
        except ValueError:
            raise ParameterRangeError(f"scaling must be 'none', 'rms' or 'peak' "
                                      f'(got {scaling!r})') from None
        self.spectrum = spectrum
        self.band = band
        self.seed = int(seed)
        self.component_count = int(component_count)
        self.scaling = mode
        self.fade_in_start_m = float(fade_in_start_m)
        self.fade_in_length_m = float(fade_in_length_m)
        self.defects = tuple(defects)
        self._warn_validity()

        rng = np.random.default_rng(self.seed)
        edges = np.geomspace(band.low_rad_per_m, band.high_rad_per_m, self.component_count + 1)
        jitter = rng.random(self.component_count)
        phase_v = rng.uniform(0.0, 2.0 * math.pi, self.component_count)
        phase_c = rng.uniform(0.0, 2.0 * math.pi, self.component_count)
        self.frequencies_rad_per_m = edges[:-1] + jitter * np.diff(edges)
        self.vertical_amplitudes_m = np.sqrt(2.0 * _bin_integrals(spectrum.vertical, edges))
        if spectrum.cross_level is not None:
            self.cross_level_amplitudes_m = np.sqrt(
                2.0 * _bin_integrals(spectrum.cross_level, edges))
        else:
            self.cross_level_amplitudes_m = np.zeros(self.component_count)
        self._coeff_v = self.vertical_amplitudes_m * np.exp(1j * phase_v)
        self._coeff_c = self.cross_level_amplitudes_m * np.exp(1j * phase_c)
        self.scale_factor = 1.0
        self.scale_factor = self._scale_factor(mode, scaling_target_m, peak_reference_length_m)
        coeff = np.stack([self._coeff_v + 0.5 * self._coeff_c,
                          self._coeff_v - 0.5 * self._coeff_c], axis=1) * self.scale_factor
        self._coeff_lr = np.ascontiguousarray(coeff)                    # (M, 2) complex
        self._coeff_real = np.ascontiguousarray(coeff.real)             # (M, 2)
        self._coeff_imag = np.ascontiguousarray(coeff.imag)
        self._table_step_m: float | None = None
        self._table: NDArray[np.complex128] | None = None

    @classmethod
    def from_preset(cls, preset: TrackPreset, *, seed: int | None = None,
                    component_count: int | None = None,
                    fade_in_start_m: float = 0.0) -> RailProfileSynthesizer:
        """Build the synthesizer a :class:`~railvib_ros.track.presets.TrackPreset` describes.

        ``seed`` and ``component_count`` override the preset's; the fade-in starts at
        ``fade_in_start_m`` (the vehicle's start position).

        Raises:
            ParameterRangeError, BandError: as the constructor.
        """
        scaling_target = preset.scaling_target_m if preset.scaling is not ScalingMode.NONE \
            else None
        return cls(spectrum=preset.track_spectrum(), band=preset.band(),
                   seed=preset.seed if seed is None else seed,
                   component_count=(preset.component_count if component_count is None
                                    else component_count),
                   speed_m_per_s=preset.speed_m_per_s, sample_rate_hz=preset.sample_rate_hz,
                   scaling=preset.scaling, scaling_target_m=scaling_target,
                   peak_reference_length_m=preset.peak_reference_length_m,
                   fade_in_start_m=fade_in_start_m, fade_in_length_m=preset.fade_in_length_m,
                   defects=preset.defects)

    # -- statistics from the components (deterministic, independent of any chunk) -----------

    @property
    def vertical_rms_m(self) -> float:
        """RMS of the scaled vertical profile z_v, √(Σ a_k²/2)·s (m)."""
        return self.scale_factor * math.sqrt(0.5 * float(np.sum(self.vertical_amplitudes_m ** 2)))

    @property
    def cross_level_rms_m(self) -> float:
        """RMS of the scaled cross-level z_c (m)."""
        return self.scale_factor * math.sqrt(
            0.5 * float(np.sum(self.cross_level_amplitudes_m ** 2)))

    @property
    def rail_rms_m(self) -> float:
        """Expected RMS of each rail, √(σ_v² + σ_c²/4) (m)."""
        return math.hypot(self.vertical_rms_m, 0.5 * self.cross_level_rms_m)

    @property
    def zero_upcrossings_per_m(self) -> float:
        """Expected zero up-crossing rate of each rail, √(m2/m0)/2π (1/m)."""
        power = self.vertical_amplitudes_m ** 2 + 0.25 * self.cross_level_amplitudes_m ** 2
        m0 = float(np.sum(power))
        m2 = float(np.sum(power * self.frequencies_rad_per_m ** 2))
        return math.sqrt(m2 / m0) / (2.0 * math.pi) if m0 > 0.0 else 0.0

    def expected_peak_m(self, reference_length_m: float) -> float:
        """Expected largest peak of each rail over ``reference_length_m`` (m).

        σ_rail·(√(2 ln N) + γ/√(2 ln N)), N = up-crossing rate × length (Davenport).

        Raises:
            ParameterRangeError: non-positive length or fewer than 10 up-crossings.
        """
        length = finite_positive('peak_reference_length_m', reference_length_m)
        return self.rail_rms_m * expected_peak_factor(self.zero_upcrossings_per_m * length)

    def _scale_factor(self, mode: ScalingMode, target_m: float | None,
                      reference_length_m: float | None) -> float:
        """Return s so that the scaled rail RMS or expected peak equals the target."""
        if mode is ScalingMode.NONE:
            return 1.0
        if target_m is None:
            raise ParameterRangeError(f'scaling {mode.value} needs scaling_target_m (m)')
        target = finite_positive('scaling_target_m', target_m)
        if self.rail_rms_m <= 0.0:
            raise ParameterRangeError('the spectrum has no power in the band: cannot scale')
        if mode is ScalingMode.RMS:
            return target / self.rail_rms_m
        if reference_length_m is None:
            raise ParameterRangeError('scaling peak needs peak_reference_length_m (m)')
        return target / self.expected_peak_m(reference_length_m)

    def _warn_validity(self) -> None:
        """Warn when the band leaves the spectrum's stated wavelength range."""
        shortest, longest = self.band.wavelengths_m
        valid_short, valid_long = self.spectrum.valid_wavelength_m
        if shortest < valid_short * (1.0 - 1e-9) or longest > valid_long * (1.0 + 1e-9):
            warnings.warn(
                f'band {shortest:.4g}-{longest:.4g} m lies outside the {valid_short:g}-'
                f'{valid_long:g} m wavelength range of the {self.spectrum.description} '
                'spectrum: the profile extrapolates the formula', SpectrumValidityWarning,
                stacklevel=3)

    # -- evaluation -----------------------------------------------------------------------

    def fade_in_weight(self, positions_m: ArrayLike) -> NDArray[np.float64]:
        """Raised-cosine fade-in weight in [0, 1] at each position (1 everywhere if L = 0)."""
        x = np.asarray(positions_m, dtype=float)
        if self.fade_in_length_m <= 0.0:
            return np.ones_like(x)
        u = np.clip((x - self.fade_in_start_m) / self.fade_in_length_m, 0.0, 1.0)
        return 0.5 * (1.0 - np.cos(math.pi * u))

    def evaluate(self, positions_m: ArrayLike) -> tuple[NDArray[np.float64],
                                                        NDArray[np.float64]]:
        """Left and right rail heights (m) at arbitrary track positions (m), any shape.

        Direct evaluation in blocks of 1024 positions (temporaries 1024 × M).

        Raises:
            ParameterRangeError: for non-finite positions.
        """
        x = np.asarray(positions_m, dtype=float)
        if not np.all(np.isfinite(x)):
            raise ParameterRangeError('positions must be finite (m)')
        flat = x.ravel()
        out = np.empty((flat.size, 2))
        for begin in range(0, flat.size, _DIRECT_BLOCK):
            block = flat[begin:begin + _DIRECT_BLOCK]
            phase = np.multiply.outer(block, self.frequencies_rad_per_m)
            out[begin:begin + block.size] = (np.cos(phase) @ self._coeff_real
                                             - np.sin(phase) @ self._coeff_imag)
        out *= self.fade_in_weight(flat)[:, None]
        left, right = rail_defect_heights(self.defects, flat)
        out[:, 0] += left
        out[:, 1] += right
        return out[:, 0].reshape(x.shape), out[:, 1].reshape(x.shape)

    def _phasor_table(self, step_m: float) -> NDArray[np.complex128]:
        """Cached table exp(iΩ_m·j·step), j < 512, for evenly spaced positions."""
        if self._table is None or self._table_step_m != step_m:
            offsets = np.arange(_UNIFORM_BLOCK, dtype=float) * step_m
            self._table = np.exp(1j * np.multiply.outer(offsets, self.frequencies_rad_per_m))
            self._table_step_m = step_m
        return self._table

    def evaluate_uniform(self, start_m: float, count: int, step_m: float) -> tuple[
            NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Positions start + n·step (n < count) and the left and right rail heights there (m).

        Fast path for streaming (:meth:`evaluate_uniform_many` with one start). Equal to
        :meth:`evaluate` at the same positions to ~1e-15 relative.

        Raises:
            ParameterRangeError: negative count, non-finite start or non-positive step.
        """
        positions, heights = self.evaluate_uniform_many([start_m], count, step_m)
        return positions[0], heights[0, :, 0], heights[0, :, 1]

    def evaluate_uniform_many(self, starts_m: ArrayLike, count: int, step_m: float) -> tuple[
            NDArray[np.float64], NDArray[np.float64]]:
        """Positions start + n·step (n < count) from each start, and the rail heights there.

        For every block of up to 512 samples, one complex product (B × M)·(M × 2k) of a cached
        table exp(iΩ_m·j·step) with the k starts' coefficients c_m·exp(iΩ_m·x0) (both rails):
        Re Σ_m c_m·exp(iΩ_m·(x0 + j·step)), all the starts (the axles of a vehicle) in one
        pass over the table. From 4096 samples on, with finufft installed, the same sums come
        from one type-1 non-uniform FFT (Barnett, Magland & af Klinteberg, SIAM J. Sci.
        Comput. 41(5), 2019): Σ_m c'_m·exp(i·n·θ_m) for n < count is its output at the modes
        n − count/2 for the points θ_m = Ω_m·step (mod 2π) and c'_m = c_m·exp(iΩ_m·x0)
        ·exp(i·(count/2)·θ_m); O(count·log count + M) instead of count·M, equal to the direct
        sum to ~1e-11 of the profile's amplitude.

        Returns:
            positions (k, count) in m and heights (k, count, 2): left, right rail (m).

        Raises:
            ParameterRangeError: negative count, non-finite start or non-positive step.
        """
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise ParameterRangeError(f'count must be an integer >= 0 (got {count!r})')
        starts = np.asarray(starts_m, dtype=float).ravel()
        if not np.all(np.isfinite(starts)):
            raise ParameterRangeError(f'start_m must be finite (got {starts_m!r})')
        step = finite_positive('step_m', step_m)
        positions = starts[:, None] + np.arange(int(count), dtype=float) * step
        out = (self._nufft_sums(starts, int(count), step) if count >= _NUFFT_MIN_SAMPLES
               else None)
        if out is None:
            out = self._table_sums(positions, step)
        heights = (out.reshape(int(count), starts.size, 2).transpose(1, 0, 2)
                   * self.fade_in_weight(positions)[:, :, None])
        if self.defects:
            heights += np.stack(rail_defect_heights(self.defects, positions), axis=-1)
        return positions, heights

    def _nufft_sums(self, starts: NDArray[np.float64], count: int,
                    step: float) -> NDArray[np.float64] | None:
        """The sums of :meth:`evaluate_uniform_many` (count, 2k) by finufft, or ``None``
        when it is not installed (an optional dependency, no rosdep key)."""
        try:
            import finufft
        except ImportError:
            return None
        frequencies = self.frequencies_rad_per_m
        points = np.mod(frequencies * step + math.pi, 2.0 * math.pi) - math.pi
        shift = np.exp(1j * (count // 2) * points)
        weights = (np.exp(1j * np.multiply.outer(starts, frequencies))[:, :, None]
                   * (self._coeff_lr * shift[:, None]))                       # (k, M, 2)
        sums = finufft.nufft1d1(points, np.ascontiguousarray(weights.transpose(0, 2, 1)
                                                             .reshape(-1, frequencies.size)),
                                count, eps=_NUFFT_TOLERANCE, isign=1, nthreads=1)
        return np.ascontiguousarray(sums.real.T)                                # (count, 2k)

    def _table_sums(self, positions: NDArray[np.float64], step: float) -> NDArray[np.float64]:
        """The sums of :meth:`evaluate_uniform_many` (count, 2k) by the phasor table."""
        table = self._phasor_table(step)
        count, columns = positions.shape[1], 2 * positions.shape[0]
        out = np.empty((count, columns))
        for begin in range(0, count, _UNIFORM_BLOCK):
            rows = min(_UNIFORM_BLOCK, count - begin)
            # c_m·exp(iΩ_m·x0) per start and rail, computed (k, M, 2) with the components
            # innermost (a ufunc loops fastest along them), used (M, k·2)
            coefficients = (np.exp(1j * np.multiply.outer(positions[:, begin],
                                                          self.frequencies_rad_per_m))[:, :, None]
                            * self._coeff_lr).transpose(1, 0, 2).reshape(-1, columns)
            out[begin:begin + rows] = (table[:rows] @ coefficients).real
        return out

    def stream(self, *, start_m: float = 0.0, speed_m_per_s: float | None = None,
               sample_rate_hz: float | None = None) -> RailProfileStream:
        """A :class:`RailProfileStream` from ``start_m`` (speed/rate default to this object's).

        Raises:
            ParameterRangeError: no speed/rate known, or non-positive values.
            BandError: band at or above the Nyquist frequency of that sampling.
        """
        speed = self.speed_m_per_s if speed_m_per_s is None else speed_m_per_s
        rate = self.sample_rate_hz if sample_rate_hz is None else sample_rate_hz
        if speed is None or rate is None:
            raise ParameterRangeError('stream needs speed_m_per_s and sample_rate_hz')
        check_nyquist(self.band, speed, rate)
        return RailProfileStream(self, start_m=start_m, step_m=speed / rate)


class RailProfileStream:
    """Consecutive chunks of the profile on the grid x_n = start + n·step (no seams)."""

    def __init__(self, synthesizer: RailProfileSynthesizer, *, start_m: float,
                 step_m: float) -> None:
        """Start at sample 0 (position ``start_m``), spacing ``step_m`` (m).

        Raises:
            ParameterRangeError: non-finite start or non-positive step.
        """
        if not math.isfinite(start_m):
            raise ParameterRangeError(f'start_m must be finite (got {start_m!r})')
        self.synthesizer = synthesizer
        self.start_m = float(start_m)
        self.step_m = finite_positive('step_m', step_m)
        self.next_index = 0

    def next_chunk(self, count: int) -> tuple[int, NDArray[np.float64], NDArray[np.float64],
                                              NDArray[np.float64]]:
        """Return (index of the first sample, positions m, left m, right m) and advance.

        Raises:
            ParameterRangeError: for a negative count.
        """
        first = self.next_index
        positions, left, right = self.synthesizer.evaluate_uniform(
            self.start_m + first * self.step_m, count, self.step_m)
        self.next_index += int(count)
        return first, positions, left, right
