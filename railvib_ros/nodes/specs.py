"""The declared parameters of the simulator and the generator (their defaults: config/nodes.yaml).

Each node declares these through :func:`railvib_ros.nodes.parameters.declare_parameters`; the
recorder's few are in its own module.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from railvib_ros.nodes.parameters import ParameterSpec
from railvib_ros.protocol import graph

if TYPE_CHECKING:  # the generator and recorder import this module: not the model
    from railvib_ros.model.parameters import VehicleParameters

__all__ = ['live_specs_of', 'SIMULATOR_LIVE_SPECS', 'SIMULATOR_SPECS', 'TRACK_OVERRIDE_SPECS',
           'TRACK_SPECS']

# the preset supplies these two defaults and their ranges (its elastic_layer_range);
# everything else comes from config/nodes.yaml
SIMULATOR_LIVE_SPECS = (
    ParameterSpec(graph.STIFFNESS_PARAMETER, float,
                  'elastic-layer stiffness Ks3 per wheel (N/m), within the preset\'s range; live',
                  read_only=False, low=1.0e2, high=1.0e10),
    ParameterSpec(graph.DAMPING_PARAMETER, float,
                  'elastic-layer damping Cs3 per wheel (N·s/m), within the preset\'s range; '
                  'live', read_only=False, low=0.0, high=1.0e7),
)


def live_specs_of(params: VehicleParameters) -> tuple[ParameterSpec, ...]:
    """:data:`SIMULATOR_LIVE_SPECS` with the ranges of ``params``' elastic_layer_range (a
    preset of config/vehicle.yaml always has one)."""
    layer_range = params.elastic_layer_range
    if layer_range is None:
        return SIMULATOR_LIVE_SPECS
    stiffness, damping = SIMULATOR_LIVE_SPECS
    return (dataclasses.replace(stiffness, low=layer_range.stiffness_n_per_m[0],
                                high=layer_range.stiffness_n_per_m[1]),
            dataclasses.replace(damping, low=layer_range.damping_n_s_per_m[0],
                                high=layer_range.damping_n_s_per_m[1]))


SIMULATOR_SPECS = (
    ParameterSpec('vehicle_preset', str, 'vehicle preset of vehicle.yaml ("" = default)'),
    ParameterSpec('track_support', str, 'the track under each wheel, of vehicle.yaml\'s '
                  'track_supports ("" = default_track_support)'),
    ParameterSpec('vehicle_config_file', str, 'vehicle YAML ("" = the package\'s own)'),
    ParameterSpec('pacing', str, 'realtime: locked to the wall clock; lockstep: one step '
                  'per input sample', choices=('realtime', 'lockstep')),
    ParameterSpec('scheme', str, 'named scheme of vehicle.yaml, e.g. paper ("" = the '
                  'accurate defaults)'),
    ParameterSpec('substeps', int, 'model sub-steps per 1 ms output step (0 = vehicle.yaml)',
                  low=0, high=100),
    ParameterSpec('input_samples_per_step', int, 'stream samples per output step: 1 '
                  'or equal to substeps (a stream at the sub-step rate)', low=1, high=100),
    ParameterSpec('rail_reconstruction', str, 'the rail between its samples ("" = '
                  'vehicle.yaml)', choices=('', 'quintic_spline', 'linear')),
    ParameterSpec('contact_model', str, 'wheel-rail contact ("" = vehicle.yaml)',
                  choices=('', 'linear', 'hertz')),
    ParameterSpec('integrator', str, 'time integrator ("" = vehicle.yaml)',
                  choices=('', 'newmark', 'exact')),
    ParameterSpec('publish_per_wheel', bool, 'publish the 16 typed per-wheel topics'),
    ParameterSpec('batch_steps', int, 'also publish the step records in batches of this many '
                  'on the step-batch topic (0 = not)', low=0, high=10000),
    ParameterSpec('publish_clock', bool, 'publish the step times (stamp_source) on /clock'),
    ParameterSpec('stamp_source', str, 'header stamps: ros_clock (the node clock at the '
                  'schedule start + simulation time) or simulation (from 0)',
                  choices=('ros_clock', 'simulation')),
    ParameterSpec('max_bridge_s', float, 'longest gap in the stream (s of samples) bridged '
                  'smoothly; a longer one begins a new segment', low=0.0, high=1.0),
    ParameterSpec('wait_for_nodes', list, 'take the first step once these nodes are matched '
                  'with the outputs both ways (railvib_ros.protocol.readiness): a simulator '
                  'started into a running stream loses no step to a late match; [] = at once'),
    ParameterSpec('wheel_flats', list, 'wheel flats, each "<wheel> length_m=… [start_m=…]" (a '
                  'fresh flat, a chord) or "… shape=rounded [depth_m=…]" (a worn one; '
                  'railvib_ros.track.defects)'),
    ParameterSpec('max_queue_s', float, 'input kept waiting at most this long (s); a chunk '
                  'beyond it is refused and counted (the generator leads by lead_s, 0.5 s: '
                  'a shorter queue would overflow in normal use)', low=1.0, high=600.0),
    ParameterSpec('max_catch_up_s', float, 'realtime: a loop later than this (s) skips the '
                  'missed steps instead of catching up, and counts them', low=0.001, high=10.0),
    ParameterSpec('max_catch_up_rate', float, 'realtime: steps after a stall run at most this '
                  'many times real time', low=1.0, high=1000.0),
    ParameterSpec('status_period_s', float, 'period of the status message (s, wall clock)',
                  low=0.05, high=60.0),
    ParameterSpec('match_timeout_s', float, 'longest wait (s) for discovered subscribers to '
                  'match the outputs before step 1', low=0.0, high=60.0),
    ParameterSpec('lockstep_batch_steps', int, 'lock-step: steps mapped to the wheels at once '
                  '(a live Ks3 change applies between two such batches)', low=1, high=10000),
    ParameterSpec('tick_steps', int, 'realtime: steps taken per wake (at most batch_steps) '
                  'while no per-step output (step topic, per-wheel topics, /clock) has a '
                  'subscriber; 1 while one has', low=1, high=1000),
    ParameterSpec(graph.RAMP_PARAMETER, float, 'a live Ks3/Cs3 change is spread over this time '
                  '(s; 0 = at once); live', read_only=False, low=0.0, high=60.0),
)
TRACK_SPECS = (
    ParameterSpec('track_preset', str, 'track preset of track.yaml ("" = default)'),
    ParameterSpec('track_config_file', str, 'track YAML ("" = the package\'s own)'),
    ParameterSpec('chunk_samples', int, 'samples per message', low=1, high=10000),
    ParameterSpec('unpaced_chunk_samples', int, 'samples per message at rate_scale 0 (fewer, '
                  'larger messages for a run as fast as the consumers go)', low=1, high=10000),
    ParameterSpec('rate_scale', float, 'publish at most this many times faster than real '
                  'time; 0 = as fast as the consumers take it (flow control)',
                  low=0.0, high=1000.0),
    ParameterSpec('lead_s', float, 'publish this far ahead (s of track time)', low=0.0,
                  high=10.0),
    ParameterSpec('start_position_m', float, 'track position of the first sample (m); the '
                  'profile fades in from there', low=-1.0e9, high=1.0e9),
    ParameterSpec('duration_s', float, 'stop streaming after this much track time (s; 0 = '
                  'never)', low=0.0, high=1.0e9),
    ParameterSpec('wait_for_nodes', list, 'start streaming once these nodes are ready (matched '
                  'both ways, see railvib_ros.protocol.readiness); [] = at once'),
    ParameterSpec('defects', list, 'local rail defects added to the preset\'s, each "dipped_joint '
                  'position_m=… total_angle_rad=… length_m=…" or "dip position_m=… depth_m=… '
                  'length_m=…" [rail=left|right] (railvib_ros.track.defects)'),
)
# overrides of the preset: declared with the preset's own values as defaults
TRACK_OVERRIDE_SPECS = (
    ParameterSpec('seed', int, 'random seed of the synthesis (same seed, same profile)',
                  low=0, high=2 ** 31 - 1),
    ParameterSpec('speed_m_per_s', float, 'vehicle speed (m/s)', low=0.1, high=150.0),
    ParameterSpec('sample_rate_hz', float, 'samples per second of track time (Hz)', low=1.0,
                  high=1.0e6),
    ParameterSpec('band_wavelength_m', str, 'synthesis band "shortest,longest" wavelength '
                  '(m); "" = the preset\'s band'),
    ParameterSpec('scaling', str, 'amplitude scaling', choices=('none', 'rms', 'peak')),
    ParameterSpec('scaling_target_m', float, 'target RMS or expected peak of each rail (m)',
                  low=0.0, high=0.1),
)
