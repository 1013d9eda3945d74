"""config/track.yaml: the shipped presets and one-line errors for bad files."""
from __future__ import annotations

import copy
import warnings

import pytest
import yaml

from railvib_ros.config import config_path
from railvib_ros.errors import ConfigError
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.spectra import SpectrumName
from railvib_ros.track.scaling import ScalingMode
from railvib_ros.track.synthesis import RailProfileSynthesizer, SpectrumValidityWarning


@pytest.fixture(scope='module')
def raw():
    with config_path('track.yaml').open(encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def write(tmp_path, data):
    path = tmp_path / 'track.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    return path


def test_shipped_presets_load():
    config = load_track_config()
    assert config.default_preset in config.presets
    assert {'paper_condition_1', 'paper_condition_2', 'paper_condition_3', 'fra_class_4_metro',
            'fra_class_5_metro', 'fra_class_6_metro'} <= set(config.presets)


def test_paper_presets_are_the_papers_bands_at_10_khz():
    # Paper: 500-1100 / 700-1300 / 900-1500 Hz, "near 0.2 / 0.1 / 0.08 mm", sampled at 10 kHz
    # because every band lies above the 500 Hz Nyquist frequency of 1 kHz.
    config = load_track_config()
    for index, band, target in ((1, (500.0, 1100.0), 2.0e-4), (2, (700.0, 1300.0), 1.0e-4),
                                (3, (900.0, 1500.0), 8.0e-5)):
        preset = config.preset(f'paper_condition_{index}')
        assert preset.band_frequency_hz == band and band[1] > 500.0
        assert preset.sample_rate_hz == 10_000.0
        assert preset.scaling is ScalingMode.PEAK and preset.scaling_target_m == target
        with pytest.warns(SpectrumValidityWarning):
            synth = RailProfileSynthesizer.from_preset(preset)
        assert synth.expected_peak_m(preset.peak_reference_length_m) == pytest.approx(target)


def test_fra_presets_are_within_validity_at_metro_speed():
    config = load_track_config()
    for track_class in (4, 5, 6):
        preset = config.preset(f'fra_class_{track_class}_metro')
        assert preset.spectrum is SpectrumName.FRA and preset.fra_class == track_class
        assert preset.speed_m_per_s == pytest.approx(80 / 3.6, rel=1e-3)
        with warnings.catch_warnings():
            warnings.simplefilter('error', SpectrumValidityWarning)
            RailProfileSynthesizer.from_preset(preset)


def mutate(data, name, change):
    data = copy.deepcopy(data)
    change(data['presets'][name])
    return data


@pytest.mark.parametrize('change, text', [
    (lambda p: p.update(colour='red'), 'presets.fra_class_4_metro: colour: unknown key'),
    (lambda p: p.pop('seed'), 'presets.fra_class_4_metro: seed: missing key'),
    (lambda p: p.pop('spectrum'), 'spectrum: missing key'),
    (lambda p: p.update(seed='four'), 'seed: must be an integer'),
    (lambda p: p.update(speed_m_per_s=float('nan')), 'speed_m_per_s: must be finite'),
    (lambda p: p.update(speed_m_per_s=0.0), 'speed_m_per_s: must be > 0'),
    (lambda p: p.update(sample_rate_hz=-1000.0), 'sample_rate_hz: must be > 0'),
    (lambda p: p.update(fra_class=7), 'fra_class: must be in'),
    (lambda p: p.update(spectrum='chinese'), 'spectrum: must be one of'),
    (lambda p: p.update(band_frequency_hz=[1.0, 2.0]), 'give exactly one of'),
    (lambda p: p.update(band_wavelength_m=[300.0, 1.5]), 'band_wavelength_m: is empty or inv'),
    (lambda p: p.update(band_wavelength_m=[1.5]), 'band_wavelength_m: must be a list of two'),
    (lambda p: p.update(scaling='rms'), 'scaling_target_m: missing key'),
    (lambda p: p.update(sample_rate_hz=20.0), 'band_wavelength_m: band upper edge .* Nyquist'),
])
def test_bad_preset_gives_one_line_error(tmp_path, raw, change, text):
    path = write(tmp_path, mutate(raw, 'fra_class_4_metro', change))
    with pytest.raises(ConfigError, match=text) as info:
        load_track_config(path)
    assert str(info.value).startswith(str(path)) and '\n' not in str(info.value)


def test_paper_band_at_1_khz_is_refused_on_load(tmp_path, raw):
    data = mutate(raw, 'paper_condition_1', lambda p: p.update(sample_rate_hz=1000.0))
    with pytest.raises(ConfigError, match=r'band_frequency_hz: .*1100 Hz.*Nyquist.*500 Hz'):
        load_track_config(write(tmp_path, data))


@pytest.mark.parametrize('change, text', [
    (lambda d: d.update(default_preset='nope'), "unknown preset 'nope'"),
    (lambda d: d.pop('presets'), 'presets: missing key'),
    (lambda d: d.update(extra=1), 'extra: unknown key'),
    (lambda d: d.update(presets={}), 'presets: must be a non-empty mapping'),
])
def test_bad_top_level_gives_one_line_error(tmp_path, raw, change, text):
    data = copy.deepcopy(raw)
    change(data)
    with pytest.raises(ConfigError, match=text):
        load_track_config(write(tmp_path, data))


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(ConfigError, match='known: fra_class_4_metro'):
        load_track_config().preset('missing')
