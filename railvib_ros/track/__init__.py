"""Track irregularity: spectra, seeded streamable synthesis and presets (pure core, no ROS).

Typical use::

    from railvib_ros.track import RailProfileSynthesizer, load_track_config

    preset = load_track_config().preset('fra_class_5_metro')
    synth = RailProfileSynthesizer.from_preset(preset)
    stream = synth.stream()                       # x_n = n·v/rate
    first, positions_m, left_m, right_m = stream.next_chunk(10)   # one 10 ms chunk at 1 kHz
"""
from __future__ import annotations

from railvib_ros.track.band import Band, check_nyquist
from railvib_ros.track.presets import TrackConfig, TrackPreset, load_track_config
from railvib_ros.track.scaling import ScalingMode
from railvib_ros.track.spectra import (
    SpectrumName, TrackSpectrum, fra_alignment, fra_cross_level, fra_vertical,
    german_cross_level, german_vertical, paper_eq19_vertical, per_hz, track_spectrum)
from railvib_ros.track.synthesis import (
    RailProfileStream, RailProfileSynthesizer, SpectrumValidityWarning, sample_positions_m)

__all__ = [
    'Band', 'RailProfileStream', 'RailProfileSynthesizer', 'ScalingMode', 'SpectrumName',
    'SpectrumValidityWarning', 'TrackConfig', 'TrackPreset', 'TrackSpectrum', 'check_nyquist',
    'fra_alignment', 'fra_cross_level', 'fra_vertical', 'german_cross_level', 'german_vertical',
    'load_track_config', 'paper_eq19_vertical', 'per_hz', 'sample_positions_m', 'track_spectrum',
]
