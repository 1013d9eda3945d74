"""Loading track irregularity presets from ``config/track.yaml`` (no ROS).

A preset names a spectrum, its coefficients, a band (as wavelengths or as temporal frequencies
at the preset's speed), the sampling, the seed, the amplitude scaling and the fade-in. Loading
validates every key: an unknown, missing, mistyped, non-finite or out-of-range value and a
band at or above the Nyquist frequency of the preset's sample rate give a one-line
:class:`~railvib_ros.errors.ConfigError` naming the file and the key.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from railvib_ros.config import (
    Field, in_range, load_preset_file, non_negative, one_of, pick_preset, positive, validate)
from railvib_ros.errors import ConfigError, ParameterRangeError
from railvib_ros.track.band import Band, check_nyquist
from railvib_ros.track.defects import defect_from_mapping, RailDefect
from railvib_ros.track.scaling import ScalingMode
from railvib_ros.track.spectra import SpectrumName, TrackSpectrum, track_spectrum

__all__ = ['BAND_SCHEMA', 'COMMON_SCHEMA', 'load_track_config', 'SCALING_SCHEMA',
           'SPECTRUM_SCHEMA', 'TRACK_FILE', 'TrackConfig', 'TrackPreset']

TRACK_FILE = 'track.yaml'
_TOP_KEYS = ('default_preset', 'presets')
_BAND_KEYS = ('band_wavelength_m', 'band_frequency_hz')

COMMON_SCHEMA: dict[str, Field] = {
    'description': Field(str, description='one line saying what the preset is'),
    'spectrum': Field(str, one_of(*(name.value for name in SpectrumName)),
                      'fra | german_low | german_high | paper_eq19'),
    'speed_m_per_s': Field(float, positive, 'vehicle speed (m/s)'),
    'sample_rate_hz': Field(float, positive, 'rate the profile is sampled at (Hz)'),
    'seed': Field(int, non_negative, 'numpy Generator seed'),
    'component_count': Field(int, in_range(1, 100000), 'cosines per process'),
    'scaling': Field(str, one_of(*(mode.value for mode in ScalingMode)), 'none | rms | peak'),
    'fade_in_length_m': Field(float, non_negative, 'raised-cosine fade-in length (m), 0: none'),
}
_DEFECTS_KEY = 'defects'  # optional: a list of local rail defects (railvib_ros.track.defects)
SPECTRUM_SCHEMA: dict[SpectrumName, dict[str, Field]] = {
    SpectrumName.FRA: {'fra_class': Field(int, in_range(1, 6), 'FRA class 1-6')},
    SpectrumName.GERMAN_LOW: {},
    SpectrumName.GERMAN_HIGH: {},
    SpectrumName.SMOOTH: {},
    SpectrumName.PAPER_EQ19: {
        'a_v_m2_rad_per_m': Field(float, positive, 'A_v of eq. 19 (m²·rad/m)'),
        'omega_c_rad_per_m': Field(float, positive, 'Ω_c of eq. 19 (rad/m)'),
    },
}
SCALING_SCHEMA: dict[ScalingMode, dict[str, Field]] = {
    ScalingMode.NONE: {},
    ScalingMode.RMS: {'scaling_target_m': Field(float, positive, 'target rail RMS (m)')},
    ScalingMode.PEAK: {
        'scaling_target_m': Field(float, positive, 'target expected rail peak (m)'),
        'peak_reference_length_m': Field(float, positive, 'length the peak refers to (m)'),
    },
}


def _band_check(value: list[float]) -> str | None:
    """Check a two-element [low, high] list of positive numbers with low < high."""
    if len(value) != 2:
        return 'must be a list of two numbers [low, high]'
    if value[0] <= 0.0:
        return 'edges must be > 0'
    if value[1] <= value[0]:
        return 'is empty or inverted: give [low, high] with low < high'
    return None


BAND_SCHEMA: dict[str, Field] = {
    'band_wavelength_m': Field(list, _band_check, '[shortest, longest] wavelength (m)'),
    'band_frequency_hz': Field(list, _band_check, '[low, high] temporal frequency (Hz)'),
}


@dataclass(frozen=True)
class TrackPreset:
    """One validated preset of ``track.yaml`` (SI units; see the file for the meaning)."""

    name: str
    description: str
    spectrum: SpectrumName
    fra_class: int | None
    a_v_m2_rad_per_m: float | None
    omega_c_rad_per_m: float | None
    band_wavelength_m: tuple[float, float] | None
    band_frequency_hz: tuple[float, float] | None
    speed_m_per_s: float
    sample_rate_hz: float
    seed: int
    component_count: int
    scaling: ScalingMode
    scaling_target_m: float | None
    peak_reference_length_m: float | None
    fade_in_length_m: float
    defects: tuple[RailDefect, ...] = ()

    def band(self) -> Band:
        """The preset's band in rad/m (frequencies are converted at the preset's speed)."""
        if self.band_wavelength_m is not None:
            return Band.from_wavelengths_m(*self.band_wavelength_m)
        assert self.band_frequency_hz is not None
        return Band.from_frequencies_hz(*self.band_frequency_hz, self.speed_m_per_s)

    def track_spectrum(self) -> TrackSpectrum:
        """The preset's :class:`~railvib_ros.track.spectra.TrackSpectrum`."""
        return track_spectrum(self.spectrum, fra_class=self.fra_class,
                              a_v_m2_rad_per_m=self.a_v_m2_rad_per_m,
                              omega_c_rad_per_m=self.omega_c_rad_per_m)

    @property
    def step_m(self) -> float:
        """Distance between samples, speed / rate (m)."""
        return self.speed_m_per_s / self.sample_rate_hz


@dataclass(frozen=True)
class TrackConfig:
    """Everything in ``track.yaml``: the presets and the default's name."""

    source: Path
    presets: dict[str, TrackPreset]
    default_preset: str

    def preset(self, name: str | None = None) -> TrackPreset:
        """Return preset ``name`` (the default preset when ``None``).

        Raises:
            ConfigError: for an unknown name, listing the known ones.
        """
        return pick_preset(self.presets, name, default=self.default_preset,
                           source=self.source)[1]


def _parse_preset(name: str, data: Any, source: Path) -> TrackPreset:
    """Validate one preset mapping and build the :class:`TrackPreset`."""
    where = f'{source}: presets.{name}'
    if not isinstance(data, dict):
        raise ConfigError(f'{where}: must be a mapping')
    # The spectrum and the scaling decide which further keys belong to the preset.
    for key in ('spectrum', 'scaling'):
        if key not in data:
            raise ConfigError(f'{where}: {key}: missing key')
    head = validate({key: data[key] for key in ('spectrum', 'scaling')},
                    {key: COMMON_SCHEMA[key] for key in ('spectrum', 'scaling')}, source=where)
    spectrum, scaling = SpectrumName(head['spectrum']), ScalingMode(head['scaling'])
    bands = [key for key in _BAND_KEYS if key in data]
    if len(bands) != 1:
        raise ConfigError(f'{where}: band_wavelength_m: give exactly one of band_wavelength_m '
                          f'and band_frequency_hz (got {len(bands)})')
    schema = {**COMMON_SCHEMA, **SPECTRUM_SCHEMA[spectrum], **SCALING_SCHEMA[scaling],
              bands[0]: BAND_SCHEMA[bands[0]]}
    if spectrum is SpectrumName.SMOOTH and scaling is not ScalingMode.NONE:
        raise ConfigError(f'{where}: scaling: a smooth rail has nothing to scale (use none)')
    defects = _parse_defects(data.get(_DEFECTS_KEY, []), where)
    values = validate({k: v for k, v in data.items() if k != _DEFECTS_KEY}, schema,
                      source=where)
    band_values = tuple(values[bands[0]])
    preset = TrackPreset(
        name=name, description=values['description'], spectrum=spectrum,
        fra_class=values.get('fra_class'), a_v_m2_rad_per_m=values.get('a_v_m2_rad_per_m'),
        omega_c_rad_per_m=values.get('omega_c_rad_per_m'),
        band_wavelength_m=band_values if bands[0] == 'band_wavelength_m' else None,
        band_frequency_hz=band_values if bands[0] == 'band_frequency_hz' else None,
        speed_m_per_s=values['speed_m_per_s'], sample_rate_hz=values['sample_rate_hz'],
        seed=values['seed'], component_count=values['component_count'], scaling=scaling,
        scaling_target_m=values.get('scaling_target_m'),
        peak_reference_length_m=values.get('peak_reference_length_m'),
        fade_in_length_m=values['fade_in_length_m'], defects=defects)
    try:
        check_nyquist(preset.band(), preset.speed_m_per_s, preset.sample_rate_hz)
    except ParameterRangeError as exc:
        raise ConfigError(f'{where}: {bands[0]}: {exc}') from None
    return preset


def _parse_defects(data: Any, where: str) -> tuple[RailDefect, ...]:
    if not isinstance(data, list) or not all(isinstance(item, dict) for item in data):
        raise ConfigError(f'{where}: {_DEFECTS_KEY}: must be a list of mappings '
                          '(kind: dipped_joint | dip, ...)')
    defects = []
    for index, item in enumerate(data):
        try:
            defects.append(defect_from_mapping(item))
        except ParameterRangeError as exc:
            raise ConfigError(f'{where}: {_DEFECTS_KEY}[{index}]: {exc}') from None
    return tuple(defects)


def load_track_config(path: Path | str | None = None) -> TrackConfig:
    """Load and validate ``track.yaml`` (the package's own unless ``path`` is given).

    Raises:
        ConfigError: one line naming the file and the offending key.
    """
    source, data = load_preset_file(path, TRACK_FILE, _TOP_KEYS)
    if not isinstance(data['default_preset'], str):
        raise ConfigError(f'{source}: default_preset: must be a string')
    presets = {str(name): _parse_preset(str(name), values, source)
               for name, values in data['presets'].items()}
    config = TrackConfig(source=source, presets=presets, default_preset=data['default_preset'])
    config.preset()  # the default must exist
    return config
