"""/diagnostics over DDS: the simulator's status says OK while all is well, and what went wrong
(level and message) in the report after a fault."""
from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import CLIENT_NODE, wait_for_subscribers
from railvib_ros.nodes.common import STREAM_QOS

SIM, TRACK = graph.SIMULATOR_NODE, graph.TRACK_NODE


def test_simulator_diagnostics_follow_its_counters(graph_runner, probe):
    reports: list[DiagnosticStatus] = []
    probe.node.create_subscription(
        DiagnosticArray, graph.DIAGNOSTICS_TOPIC,
        lambda message: reports.extend(s for s in message.status
                                       if s.name == f'/{SIM}'), 10)
    graph_runner.start(SIM)
    graph_runner.start(TRACK, parameters={'duration_s': 10.0,
                                          'wait_for_nodes': [SIM, CLIENT_NODE]})
    probe.wait_until(lambda: any(r.level == DiagnosticStatus.OK and 'stepping' in r.message
                                 for r in reports), timeout_s=30.0,
                     describe=lambda: [(r.level, r.message) for r in reports])
    values = {kv.key: kv.value for kv in reports[-1].values}
    assert int(values['steps']) > 0 and int(values['chunks_accepted']) > 0
    assert reports[-1].hardware_id == 'railvib_ros'
    # a malformed chunk (layout of 3 fields) from a second publisher of the stream: dropped,
    # an error in the next report (so is the second publisher, while it is there)
    chunks = probe.node.create_publisher(Float64MultiArray, graph.IRREGULARITY_TOPIC,
                                         STREAM_QOS)
    wait_for_subscribers(chunks, 1, timeout_s=10.0)
    bad = Float64MultiArray()
    bad.layout.dim = [MultiArrayDimension(label='samples', size=1, stride=3),
                      MultiArrayDimension(label='index,left_m,right_m', size=3, stride=1)]
    bad.data = [0.0, 0.0, 0.0]
    seen = len(reports)
    chunks.publish(bad)
    probe.wait_until(lambda: any(r.level == DiagnosticStatus.ERROR
                                 and '1 malformed chunk(s)' in r.message
                                 for r in reports[seen:]), timeout_s=10.0,
                     describe=lambda: [(r.level, r.message) for r in reports[seen:]])
    assert any('1 other generator(s) on the stream' in r.message for r in reports[seen:])
    probe.node.destroy_publisher(chunks)
    seen = len(reports)
    probe.wait_until(lambda: any('other generator' not in r.message for r in reports[seen:]),
                     timeout_s=10.0)
    # a refused parameter change: a warning; then, nothing new, OK again
    assert not probe.set_parameter(SIM, 'elastic_layer_stiffness_n_per_m', math.nan).successful
    seen = len(reports)
    probe.wait_until(lambda: any(r.level == DiagnosticStatus.WARN
                                 and '1 parameter changes refused' in r.message
                                 for r in reports[seen:]), timeout_s=10.0)
    seen = len(reports)
    probe.wait_until(lambda: any(r.level == DiagnosticStatus.OK for r in reports[seen:]),
                     timeout_s=10.0)
    assert graph_runner.stop() == {SIM: 0, TRACK: 0}


def test_generator_and_recorder_report_too(graph_runner, probe, tmp_path):
    reports: dict[str, list[DiagnosticStatus]] = {}
    probe.node.create_subscription(
        DiagnosticArray, graph.DIAGNOSTICS_TOPIC,
        lambda message: [reports.setdefault(s.name, []).append(s) for s in message.status], 10)
    # the generator waits for a simulator that is not there yet: it says so
    graph_runner.start(TRACK, parameters={'duration_s': 0.5, 'wait_for_nodes': [SIM]})
    probe.wait_until(lambda: any(r.level == DiagnosticStatus.WARN and
                                 r.message.startswith('waiting for: /vehicle_simulator')
                                 for r in reports.get(f'/{TRACK}', [])), timeout_s=30.0)
    graph_runner.start(graph.RECORDER_NODE, parameters={'bag_path': str(tmp_path / 'bag')})
    graph_runner.start(SIM)
    probe.wait_until(lambda: any(r.message == 'stream ended after 500 samples'
                                 for r in reports.get(f'/{TRACK}', [])), timeout_s=30.0)
    probe.wait_until(lambda: any(r.level == DiagnosticStatus.OK and r.message.startswith(
        'recording: ') and r.message != 'recording: 0 messages'
        for r in reports.get(f'/{graph.RECORDER_NODE}', [])), timeout_s=30.0)
    assert graph_runner.stop() == {TRACK: 0, graph.RECORDER_NODE: 0, SIM: 0}
