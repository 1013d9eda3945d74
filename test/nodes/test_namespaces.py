"""A train: two vehicles in two namespaces (``-r __ns:=/car1``, ``/car2``), each with its own
generator, recorded by one recorder in one bag — and no cross-talk between them."""
from __future__ import annotations

import numpy as np

from railvib_ros import graph
from railvib_ros.analysis.bag import read_step_records
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel

SIM, TRACK, RECORDER = graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE
LOOKAHEAD = kernel(load_vehicle_config().simulation.rail_reconstruction).lookahead
SAMPLES = 1000  # 1 s of the default 1 kHz stream


def test_two_vehicles_in_two_namespaces_do_not_cross_talk(graph_runner, probe, tmp_path,
                                                          offline, recorded_counts):
    bag = tmp_path / 'bag'
    seeds = {'car1': 3, 'car2': 4}
    steps = {car: f'/{car}{graph.STEP_TOPIC}' for car in seeds}
    topics = list(steps.values()) + [f'/{car}{graph.IRREGULARITY_TOPIC}' for car in seeds]
    graph_runner.start(RECORDER, parameters={'bag_path': str(bag), 'topics': topics})
    for car, seed in seeds.items():
        # lock-step: deterministic, so each bag topic can be held against the offline core
        graph_runner.start(SIM, namespace=f'/{car}', parameters={
            'pacing': 'lockstep', 'wait_for_nodes': [f'/{RECORDER}']})
        # relative names resolve in the car's namespace: its own simulator
        graph_runner.start(TRACK, namespace=f'/{car}', parameters={
            'seed': seed, 'duration_s': SAMPLES / 1000, 'rate_scale': 2.0,
            'wait_for_nodes': [SIM, f'/{RECORDER}']})
    probe.wait_until(lambda: all(recorded_counts(bag).get(topic, 0) >= SAMPLES - LOOKAHEAD
                                 for topic in steps.values()), timeout_s=60.0)
    codes = graph_runner.stop()
    assert set(codes.values()) == {0} and len(codes) == 5, codes
    outputs = {}
    for car, seed in seeds.items():
        records = read_step_records(bag, topic=steps[car])
        assert np.unique(records.run_id).size == 1  # one simulator on the topic
        np.testing.assert_array_equal(records.step_index, np.arange(1, SAMPLES - LOOKAHEAD + 1))
        expected = offline(sample_count=SAMPLES, seed=seed)
        np.testing.assert_allclose(records.hub_acceleration_m_per_s2,
                                   expected.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
        outputs[car] = records.hub_acceleration_m_per_s2
    assert not np.allclose(outputs['car1'], outputs['car2'], rtol=0, atol=1e-6)


def test_a_remapped_topic_is_recorded_under_its_new_name(graph_runner, ros_node, tmp_path):
    from std_msgs.msg import Float64MultiArray
    from rosbags.highlevel import AnyReader

    from railvib_ros.graph_runner import wait_for_subscribers
    from railvib_ros.nodes.common import STREAM_QOS

    bag = tmp_path / 'bag'
    graph_runner.start(RECORDER, parameters={'bag_path': str(bag), 'topics': [
        graph.relative(graph.STEP_TOPIC)]}, ros_args=['-r', 'railvib/vehicle/step:=car9/step'])
    publisher = ros_node.create_publisher(Float64MultiArray, '/car9/step', STREAM_QOS)
    wait_for_subscribers(publisher, 1, timeout_s=15.0)
    assert graph_runner.stop() == {RECORDER: 0}
    with AnyReader([bag]) as reader:
        assert [c.topic for c in reader.connections] == ['/car9/step']
