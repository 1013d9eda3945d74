"""Loading vehicle presets and simulation settings from ``config/vehicle.yaml``."""
from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from railvib_ros.config import (
    check_keys, Field, load_preset_file, pick_preset, positive, validate)
from railvib_ros.errors import ConfigError
from railvib_ros.model.assembly import static_equilibrium
from railvib_ros.model.parameters import (
    ContactModel, ElasticLayerRange, Integrator, Reconstruction, SIMULATION_SCHEMA,
    SimulationSettings, TRACK_LAYER_SCHEMA, TrackLayer, TrackSupport, VEHICLE_SCHEMA,
    VehicleParameters)
from railvib_ros.model.track_support import spread_over_rail_seats

__all__ = ['load_vehicle_config', 'logger', 'static_deflection_warning', 'VEHICLE_FILE',
           'VehicleConfig']

VEHICLE_FILE = 'vehicle.yaml'
_TOP_KEYS = ('default_preset', 'table2_ks3_n_per_m', 'presets', 'simulation', 'schemes')
# a vehicle file without them (version 0.1's) runs on the rigid track
_TRACK_KEYS = ('default_track_support', 'track_supports')
_RIGID = 'rigid'
_RANGE_KEY = 'elastic_layer_range'
_RANGE_SCHEMA = {'stiffness_n_per_m': Field(list), 'damping_n_s_per_m': Field(list)}
_SPREAD_SCHEMA = {'sleeper_spacing_m': Field(float, positive),
                  'rail_bending_stiffness_n_m2': Field(float, positive)}
logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class VehicleConfig:
    """Everything in ``vehicle.yaml``: presets, track supports, their defaults, Table 2 and
    the settings. A rigid track is the support ``None``."""

    source: Path
    presets: dict[str, VehicleParameters]
    default_preset: str
    table2_ks3_n_per_m: tuple[float, ...]
    simulation: SimulationSettings
    schemes: dict[str, SimulationSettings]
    track_supports: dict[str, TrackSupport | None]
    default_track_support: str

    def track_support(self, name: str | None) -> TrackSupport | None:
        """The named track support (the default when empty); ``None`` for a rigid track.

        Raises:
            ConfigError: for an unknown name, listing the known ones.
        """
        name = name or self.default_track_support
        if name not in self.track_supports:
            raise ConfigError(f'{self.source}: track_supports: unknown track support {name!r} '
                              f'(known: {", ".join(sorted(self.track_supports))})')
        return self.track_supports[name]

    def scheme(self, name: str | None) -> SimulationSettings:
        """Settings of the named scheme (``simulation`` with its overrides), or the defaults.

        Raises:
            ConfigError: for an unknown name, listing the known ones.
        """
        if not name:
            return self.simulation
        if name not in self.schemes:
            raise ConfigError(f'{self.source}: schemes: unknown scheme {name!r} '
                              f'(known: {", ".join(sorted(self.schemes))})')
        return self.schemes[name]

    def settings(self, *, scheme: str | None = None, substeps: int | None = None,
                 contact_model: str | None = None, integrator: str | None = None,
                 rail_reconstruction: str | None = None) -> SimulationSettings:
        """The settings of ``scheme`` with the given overrides (``None``, 0 or '' = keep).

        The one place where the CLI's options and the node's parameters become settings.

        Raises:
            ConfigError: for an unknown scheme or value, or sub-steps < 0.
        """
        settings = self.scheme(scheme)
        changes: dict[str, Any] = {}
        if substeps:
            if substeps < 0:
                raise ConfigError(f'substeps must be >= 1, got {substeps}')
            changes['substeps'] = int(substeps)
        for key, kind, value in (('contact_model', ContactModel, contact_model),
                                 ('integrator', Integrator, integrator),
                                 ('rail_reconstruction', Reconstruction, rail_reconstruction)):
            if value:
                try:
                    changes[key] = kind(value)
                except ValueError:
                    raise ConfigError(f'{key}: unknown value {value!r} (known: '
                                      f'{", ".join(v.value for v in kind)})') from None
        return dataclasses.replace(settings, **changes)

    def preset(self, name: str | None = None, *,
               track_support: str | None = None) -> VehicleParameters:
        """Return preset ``name`` (the default preset when ``None``) on ``track_support``
        (the default support when ``None``).

        A preset whose static deflection is absurd is returned with a logged warning that
        says why (see :func:`static_deflection_warning`).

        Raises:
            ConfigError: for an unknown name or support, listing the known ones.
        """
        name, params = pick_preset(self.presets, name, default=self.default_preset,
                                   source=self.source)
        params = dataclasses.replace(params, track_support=self.track_support(track_support))
        warning = static_deflection_warning(params, self.simulation.absurd_static_deflection_m)
        if warning:
            logger.warning('%s: preset %s: %s', self.source, name, warning)
        return params


def load_vehicle_config(path: Path | str | None = None) -> VehicleConfig:
    """Load and validate ``vehicle.yaml`` (the package's own unless ``path`` is given).

    Raises:
        ConfigError: one line naming the file and the offending key.
    """
    source, data = load_preset_file(path, VEHICLE_FILE, _TOP_KEYS, optional=_TRACK_KEYS)
    presets = {name: _preset(values, f'{source}: presets.{name}')
               for name, values in data['presets'].items()}
    settings = _settings(data['simulation'], f'{source}: simulation')
    if not isinstance(data['schemes'], dict):
        raise ConfigError(f'{source}: schemes: must be a mapping of scheme names')
    schemes = {}
    for name, overrides in data['schemes'].items():
        if not isinstance(overrides, dict):
            raise ConfigError(f'{source}: schemes.{name}: must be a mapping of settings')
        schemes[name] = _settings({**data['simulation'], **overrides},
                                  f'{source}: schemes.{name}')
    table2 = data['table2_ks3_n_per_m']
    if (not isinstance(table2, list) or not table2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
                       for v in table2)):
        raise ConfigError(f'{source}: table2_ks3_n_per_m: must be a list of numbers > 0')
    supports = data.get('track_supports', {_RIGID: {'layers': []}})
    if not isinstance(supports, dict) or not supports:
        raise ConfigError(f'{source}: track_supports: must be a non-empty mapping of names')
    config = VehicleConfig(source=source, presets=presets,
                           default_preset=str(data['default_preset']),
                           table2_ks3_n_per_m=tuple(float(v) for v in table2),
                           simulation=settings, schemes=schemes,
                           track_supports={str(name): _track_support(
                               str(name), values, f'{source}: track_supports.{name}')
                               for name, values in supports.items()},
                           default_track_support=str(data.get('default_track_support',
                                                              _RIGID)))
    if config.default_preset not in presets:
        raise ConfigError(f'{source}: default_preset: unknown preset {config.default_preset!r}')
    if config.default_track_support not in config.track_supports:
        raise ConfigError(f'{source}: default_track_support: unknown track support '
                          f'{config.default_track_support!r}')
    return config


def _preset(values: object, source: str) -> VehicleParameters:
    """A ``presets`` entry: the schema's values and the ``elastic_layer_range`` they must be
    in."""
    if not isinstance(values, dict):
        raise ConfigError(f'{source}: must be a mapping of parameters')
    if _RANGE_KEY not in values:
        raise ConfigError(f'{source}: {_RANGE_KEY}: missing key')
    bounds = validate(values[_RANGE_KEY], _RANGE_SCHEMA, source=f'{source}: {_RANGE_KEY}')
    for key, pair in bounds.items():
        if len(pair) != 2 or not 0 <= pair[0] <= pair[1]:
            raise ConfigError(f'{source}: {_RANGE_KEY}: {key}: must be [low, high] with '
                              f'0 <= low <= high (got {pair!r})')
    layer_range = ElasticLayerRange(**{key: tuple(pair) for key, pair in bounds.items()})
    params = VehicleParameters(**validate({k: v for k, v in values.items() if k != _RANGE_KEY},
                                          VEHICLE_SCHEMA, source=source),
                               elastic_layer_range=layer_range)
    for key, problem in (
            ('elastic_layer_stiffness_n_per_m', layer_range.problem(
                stiffness_n_per_m=params.elastic_layer_stiffness_n_per_m)),
            ('elastic_layer_damping_n_s_per_m', layer_range.problem(
                damping_n_s_per_m=params.elastic_layer_damping_n_s_per_m))):
        if problem:
            raise ConfigError(f'{source}: {key}: {problem}')
    return params


def _track_support(name: str, values: object, source: str) -> TrackSupport | None:
    """A ``track_supports`` entry: ``layers`` (per wheel, or per rail seat with ``spread``)."""
    if not isinstance(values, dict):
        raise ConfigError(f'{source}: must be a mapping with layers (and spread)')
    check_keys(values, ('layers',), source=source, optional=('spread',))
    if not isinstance(values['layers'], list):
        raise ConfigError(f'{source}: layers: must be a list of layers, rail first')
    layers = tuple(TrackLayer(**validate(layer, TRACK_LAYER_SCHEMA,
                                         source=f'{source}: layers[{number}]'))
                   for number, layer in enumerate(values['layers']))
    layer_names = [layer.name for layer in layers]
    if (len(set(layer_names)) < len(layer_names) or 'hub' in layer_names
            or not all(n.isidentifier() for n in layer_names)):
        raise ConfigError(f'{source}: layers: names must be distinct identifiers other than '
                          f'hub, got {layer_names}')
    if 'spread' in values:
        spread = validate(values['spread'], _SPREAD_SCHEMA, source=f'{source}: spread')
        if not layers:
            raise ConfigError(f'{source}: spread: needs layers to spread')
        return spread_over_rail_seats(name, layers, **spread)
    return TrackSupport(name=name, layers=layers) if layers else None


def _settings(values: object, source: str) -> SimulationSettings:
    raw = validate(values, SIMULATION_SCHEMA, source=source)
    return SimulationSettings(
        output_step_s=raw['output_step_s'], substeps=raw['substeps'],
        contact_model=ContactModel(raw['contact_model']),
        integrator=Integrator(raw['integrator']),
        rail_reconstruction=Reconstruction(raw['rail_reconstruction']),
        hertz_tolerance_n=raw['hertz_tolerance_n'],
        elastic_layer_ramp_stage_s=raw['elastic_layer_ramp_stage_s'],
        elastic_layer_ramp_s_per_decade=raw['elastic_layer_ramp_s_per_decade'],
        segment_fade_in_s=raw['segment_fade_in_s'],
        absurd_static_deflection_m=raw['absurd_static_deflection_m'],
        under_sampled_fourth_difference_m=raw['under_sampled_fourth_difference_m'],
        under_sampled_rate_exponent=raw['under_sampled_rate_exponent'],
        under_sampled_hold_s=raw['under_sampled_hold_s'])


def static_deflection_warning(params: VehicleParameters, limit_m: float) -> str | None:
    """Return why a parameter set's static deflection is absurd, or ``None`` when it is not.

    A set is absurd when any suspension element is compressed by more than ``limit_m``.
    """
    compression = static_equilibrium(params).element_compression_m
    worst = max(compression, key=lambda name: compression[name])
    if compression[worst] <= limit_m:
        return None
    total = sum(value for name, value in compression.items()
                if name.startswith(('secondary_bogie1_left', 'primary_axle1_left',
                                    'elastic_layer_axle1_left', 'contact_axle1_left')))
    return (f'absurd static deflection: {worst} is compressed {compression[worst]:.3g} m '
            f'(limit {limit_m:g} m), the car sags {total:.3g} m under gravity; '
            'stiffnesses printed in N/m are probably meant as kN/m')
