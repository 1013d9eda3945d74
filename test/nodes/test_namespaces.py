"""A train as the launch file starts it (``graph.full_run``): two vehicles in two namespaces
(``/train/car1``, ``/train/car2``), each with its own generator, the second car 25 m behind the
first on the same rail, recorded by one recorder in one bag — and no cross-talk between them.
Remapped topics are recorded under their new names."""
from __future__ import annotations

import numpy as np

from railvib_ros.protocol import graph
from railvib_ros.analysis.bag import read_step_records

SIM, TRACK, RECORDER = graph.SIMULATOR_NODE, graph.TRACK_NODE, graph.RECORDER_NODE
SAMPLES = 1000  # 1 s of the default 1 kHz stream


def test_two_vehicles_in_two_namespaces_do_not_cross_talk(graph_runner, probe, tmp_path,
                                                          offline, recorded_counts):
    bag = tmp_path / 'bag'
    spacing_m = 25.0
    graph_runner.start_run(
        graph.full_run(namespace='/train', vehicles=2, car_spacing_m=spacing_m,
                       bag_path=str(bag)),
        # lock-step: deterministic, so each bag topic can be held against the offline core
        overrides={SIM: {'pacing': 'lockstep'},
                   TRACK: {'duration_s': SAMPLES / 1000, 'rate_scale': 2.0}})
    starts_m = {'car1': 0.0, 'car2': -spacing_m}
    steps = {car: f'/train/{car}{graph.STEP_TOPIC}' for car in starts_m}
    probe.wait_until(lambda: all(recorded_counts(bag).get(topic, 0) >= SAMPLES
                                 for topic in steps.values()), timeout_s=60.0)
    codes = graph_runner.stop()
    assert set(codes.values()) == {0} and len(codes) == 5, codes
    outputs = {}
    for car, start_m in starts_m.items():
        records = read_step_records(bag, topic=steps[car])
        assert np.unique(records.run_id).size == 1  # one simulator on the topic
        np.testing.assert_array_equal(records.step_index, np.arange(1, SAMPLES + 1))
        # each car on its own stretch of the one rail: the generator's, not the other car's
        expected = offline(sample_count=SAMPLES, start_m=start_m)
        np.testing.assert_allclose(records.hub_acceleration_m_per_s2,
                                   expected.hub_acceleration_m_per_s2, rtol=0, atol=1e-9)
        outputs[car] = records.hub_acceleration_m_per_s2
    assert not np.allclose(outputs['car1'], outputs['car2'], rtol=0, atol=1e-6)


def test_a_remapped_topic_is_recorded_under_its_new_name(graph_runner, ros_node, tmp_path):
    from std_msgs.msg import Float64MultiArray
    from rosbags.highlevel import AnyReader

    from railvib_ros.harness.graph_runner import wait_for_subscribers
    from railvib_ros.nodes.common import STREAM_QOS

    bag = tmp_path / 'bag'
    graph_runner.start(RECORDER, parameters={'bag_path': str(bag), 'topics': [
        graph.relative(graph.STEP_TOPIC)]}, ros_args=['-r', 'railvib/vehicle/step:=car9/step'])
    publisher = ros_node.create_publisher(Float64MultiArray, '/car9/step', STREAM_QOS)
    wait_for_subscribers(publisher, 1, timeout_s=15.0)
    assert graph_runner.stop() == {RECORDER: 0}
    with AnyReader([bag]) as reader:
        assert [c.topic for c in reader.connections] == ['/car9/step']
