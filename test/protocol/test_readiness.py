"""The handshake's rule (railvib_ros.protocol.readiness): every link among the waited-for nodes is
matched at both ends before the stream starts."""
from __future__ import annotations

import pytest

from railvib_ros.protocol.readiness import matched_peers, missing_links, ReadyReport

GEN, SIM, REC = '/track_irregularity', '/vehicle_simulator', '/bag_recorder'
STREAM, STEP = '/railvib/track/irregularity', '/railvib/vehicle/step'


def _report(node, subscribed=None, publishing=None):
    return ReadyReport(node=node, subscribed=subscribed or {}, publishing=publishing or {})


READY = {
    SIM: _report(SIM, {STREAM: (GEN,)}, {STEP: (REC,)}),
    REC: _report(REC, {STREAM: (GEN,), STEP: (SIM,)}),
}


def _missing(reports, stream_matched=(SIM, REC), subscribers=None):
    return missing_links(streamer=GEN, streams={STREAM: stream_matched},
                         waited_for=[SIM, REC], reports=reports,
                         subscribers=subscribers or {STEP: [REC]})


def test_all_links_matched_both_ways_is_ready():
    assert _missing(READY) == []


@pytest.mark.parametrize('reports, stream_matched, expected', [
    ({SIM: READY[SIM]}, (SIM, REC), f'{REC}: no ready report'),
    # the generator's writer has not matched the recorder's reader yet
    (READY, (SIM,), f'{REC}: {STREAM} not matched both ways'),
    # the recorder's reader has not matched the generator's writer yet
    ({**READY, REC: _report(REC, {STREAM: (), STEP: (SIM,)})}, (SIM, REC),
     f'{REC}: {STREAM} not matched both ways'),
    # the simulator's step writer has not matched the recorder
    ({**READY, SIM: _report(SIM, {STREAM: (GEN,)}, {STEP: ()})}, (SIM, REC),
     f'{SIM} -> {REC}: {STEP} not matched both ways'),
    # the recorder's step reader has not matched the simulator
    ({**READY, REC: _report(REC, {STREAM: (GEN,), STEP: ()})}, (SIM, REC),
     f'{SIM} -> {REC}: {STEP} not matched both ways'),
])
def test_any_unmatched_end_blocks(reports, stream_matched, expected):
    missing = _missing(reports, stream_matched)
    assert any(expected in line for line in missing), missing


def test_a_node_off_the_stream_needs_only_its_own_links():
    # a test's probe listening to the steps only: the stream link is not asked of it
    probe = '/railvib_test_client'
    reports = {SIM: _report(SIM, {STREAM: (GEN,)}, {STEP: (probe,)}),
               probe: _report(probe, {STEP: (SIM,)})}
    assert missing_links(streamer=GEN, streams={STREAM: (SIM,)},
                         waited_for=[SIM, probe], reports=reports,
                         subscribers={STEP: [probe]}) == []


def test_matched_peers_claims_none_while_some_are_unmatched():
    assert matched_peers(2, [REC, SIM]) == (REC, SIM)
    assert matched_peers(1, [REC, SIM]) == ()


def test_report_round_trip_and_malformed_report():
    assert ReadyReport.decode(READY[REC].encode()) == READY[REC]
    with pytest.raises(ValueError, match='not a ready report'):
        ReadyReport.decode('{"node": 1}')
