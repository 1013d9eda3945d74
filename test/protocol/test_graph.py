"""The graph description: run arguments (config/launch.yaml, launch strings) and full_run."""
from __future__ import annotations

import pytest
import yaml

from railvib_ros.protocol import graph
from railvib_ros.errors import ConfigError

SIM, TRACK, RECORDER = graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE


def test_launch_strings_are_parsed_as_yaml_scalars_and_checked():
    arguments = graph.launch_arguments({'vehicles': '3', 'record': 'false', 'namespace': 'a',
                                        'use_sim_time': 'true', 'bag_path': '1e3'})
    assert arguments['vehicles'] == 3 and arguments['record'] is False
    assert arguments['use_sim_time'] is True
    assert arguments['bag_path'] == '1e3'  # strings stay strings
    assert arguments['car_spacing_m'] == graph.launch_defaults()['car_spacing_m']
    with pytest.raises(ConfigError, match='vehicles: must be in'):
        graph.launch_arguments({'vehicles': '0'})
    with pytest.raises(ConfigError, match='record: must be true or false'):
        graph.launch_arguments({'record': 'maybe'})
    with pytest.raises(ConfigError, match='unknown launch argument.*vehicle\\b'):
        graph.launch_arguments({'vehicle': '2'})


def test_one_vehicle_in_a_namespace():
    nodes = graph.full_run(namespace='car2/', vehicles=1, record=True, bag_path='/tmp/b')
    assert [(n.name, n.namespace) for n in nodes] == [
        (RECORDER, '/car2'), (SIM, '/car2'), (TRACK, '/car2')]
    by_name = {n.name: n.parameters for n in nodes}
    assert by_name[RECORDER] == {'bag_path': '/tmp/b'}  # the default topics, relative
    assert by_name[SIM] == {'wait_for_nodes': ['/car2/bag_recorder']}
    assert by_name[TRACK] == {'wait_for_nodes': [SIM, '/car2/bag_recorder']}


def test_a_train_without_recorder_on_sim_time():
    nodes = graph.full_run(vehicles=3, car_spacing_m=20.0, record=False, use_sim_time=True)
    assert [(n.name, n.namespace) for n in nodes] == [
        (name, f'/car{k}') for k in (1, 2, 3) for name in (SIM, TRACK)]
    simulators = [n.parameters for n in nodes if n.name == SIM]
    # one clock for the graph: car 1's
    assert [p.get('publish_clock', False) for p in simulators] == [True, False, False]
    assert all(n.parameters['use_sim_time'] for n in nodes)
    generators = [n.parameters for n in nodes if n.name == TRACK]
    assert [p.get('start_position_m', 0.0) for p in generators] == [0.0, -20.0, -40.0]
    assert all(p['wait_for_nodes'] == [SIM] for p in generators)
    # launch_ros refuses an empty list as a parameter value
    assert all(value != [] for node in nodes for value in node.parameters.values())


def test_a_recorded_train_records_every_car_in_one_bag():
    (recorder, *_) = graph.full_run(namespace='/t', vehicles=2)
    assert recorder.namespace == '/t'
    assert recorder.parameters['topics'] == [
        'car1/railvib/vehicle/step', 'car1/railvib/vehicle/step_layout',
        'car1/railvib/track/irregularity', 'car2/railvib/vehicle/step',
        'car2/railvib/vehicle/step_layout', 'car2/railvib/track/irregularity']


def test_impacts_feed_hertz_contact_a_sample_per_sub_step_in_messages_as_long():
    # impacts:=true: the stream at impact_substeps x the 1 kHz step rate, each message the
    # same 50 ms of track as at 1 sample a step (config/nodes.yaml's chunk_samples)
    nodes = graph.full_run(impacts=True, impact_substeps=10, vehicles=2)
    chunk = yaml.safe_load(graph.parameters_file().read_text())[TRACK]['ros__parameters'][
        'chunk_samples']
    for node in nodes:
        if node.name == SIM:
            assert {k: node.parameters[k] for k in ('scheme', 'substeps',
                                                    'input_samples_per_step')} == {
                'scheme': 'hertz', 'substeps': 10, 'input_samples_per_step': 10}
        if node.name == TRACK:
            assert node.parameters['sample_rate_hz'] == 10000.0
            assert node.parameters['chunk_samples'] == 10 * chunk
    assert graph.launch_arguments({'impacts': 'true'})['impacts'] is True
    assert graph.launch_defaults()['impacts'] is False
    plain = graph.full_run()
    assert all('substeps' not in n.parameters and 'sample_rate_hz' not in n.parameters
               for n in plain)


def test_unknown_run_arguments_are_refused():
    with pytest.raises(ConfigError, match='unknown argument'):
        graph.full_run(params_file='x.yaml')
