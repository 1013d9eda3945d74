"""ROS side of the start-up handshake (:mod:`railvib_ros.protocol.readiness`): report and wait.

:class:`ReadinessReporter` makes any node publish what it is matched with on the latched
:data:`railvib_ros.protocol.graph.READY_TOPIC`; :class:`ReadinessGate` tells the streamer which of
the nodes it waits for are not ready yet. A test's own rclpy node can join the handshake with a
reporter and be waited for like the graph's nodes.
"""
from __future__ import annotations

import threading
from typing import Any, Iterable, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

from railvib_ros.protocol import graph
from railvib_ros.nodes.common import LATCHED_QOS, quiet_at_shutdown
from railvib_ros.protocol.readiness import endpoint_name, matched_peers, missing_links, ReadyReport

__all__ = ['READY_QOS', 'ReadinessGate', 'ReadinessReporter']

READY_QOS = LATCHED_QOS
"""Latched: a late subscriber gets each live node's last report; a dead node's goes with it."""

REPORT_PERIOD_S = 0.05
"""How often (s) a node re-checks its matches; it publishes on a change, and at least every
:data:`REPEAT_S` (the latched report reaches late joiners; the repeat is for a lost one)."""
REPEAT_S = 1.0

_INFRASTRUCTURE_TOPICS = ('/rosout', '/parameter_events', graph.READY_TOPIC,
                          graph.DIAGNOSTICS_TOPIC)


def _peers(infos: Iterable) -> list[str]:
    return [endpoint_name(info.node_namespace, info.node_name) for info in infos]


def own_report(node: Node) -> ReadyReport:
    """What ``node``'s railvib publishers and subscriptions are matched with, now."""
    infrastructure = {node.resolve_topic_name(topic) for topic in _INFRASTRUCTURE_TOPICS}
    subscribed = {
        s.topic_name: matched_peers(s.get_publisher_count(),
                                    _peers(node.get_publishers_info_by_topic(s.topic_name)))
        for s in node.subscriptions if s.topic_name not in infrastructure}
    publishing = {
        p.topic_name: matched_peers(p.get_subscription_count(),
                                    _peers(node.get_subscriptions_info_by_topic(p.topic_name)))
        for p in node.publishers if p.topic_name not in infrastructure}
    return ReadyReport(node=node.get_fully_qualified_name(), subscribed=subscribed,
                       publishing=publishing)


class ReadinessReporter:
    """Publish ``node``'s :class:`ReadyReport` whenever it changes (checked every 50 ms).

    Create it after the node's publishers and subscriptions; it reports from the first spin of
    the node's executor on, i.e. once the node's callbacks can run.
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._publisher = node.create_publisher(String, graph.READY_TOPIC, READY_QOS)
        self._last = ''
        self._counts: tuple[int, ...] = ()
        self._unchanged = 0
        # steady: with use_sim_time the ROS clock may wait on the /clock this node publishes
        self.timer = node.create_timer(REPORT_PERIOD_S, quiet_at_shutdown(node, self._report),
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _report(self) -> None:
        # the match counts are cheap, the peer names are graph queries: those only when a
        # count moved, or for the periodic repeat (which also catches a peer replaced by
        # another between two looks)
        node = self._node
        counts = tuple(s.get_publisher_count() for s in node.subscriptions) + tuple(
            p.get_subscription_count() for p in node.publishers)
        self._unchanged += 1
        repeat = self._unchanged * REPORT_PERIOD_S >= REPEAT_S
        if counts == self._counts and not repeat:
            return
        self._counts = counts
        text = own_report(node).encode()
        if text != self._last or repeat:
            self._publisher.publish(String(data=text))
            self._last = text
            self._unchanged = 0


class ReadinessGate:
    """Collect the ready reports and say which of ``waited_for`` block the streams of
    ``publishers``.

    Args:
        node: the streaming node.
        publishers: its stream publishers (a waited-for node that subscribes to one must be
            matched on it).
        waited_for: node names; relative ones are resolved in ``node``'s namespace.
    """

    def __init__(self, node: Node, publishers: Sequence[Any], waited_for: Iterable[str]) -> None:
        self._node = node
        self._publishers = tuple(publishers)
        self.waited_for = tuple(
            name if name.startswith('/') else endpoint_name(node.get_namespace(), name)
            for name in waited_for)
        self._reports: dict[str, ReadyReport] = {}
        self._lock = threading.Lock()
        self.malformed_reports = 0
        node.create_subscription(String, graph.READY_TOPIC, self._on_report, READY_QOS)

    def _on_report(self, message: String) -> None:
        try:
            report = ReadyReport.decode(message.data)
        except ValueError:
            self.malformed_reports += 1
            return
        with self._lock:
            self._reports[report.node] = report

    def missing(self) -> list[str]:
        """Reasons the stream must still wait (empty: every waited-for node is ready)."""
        if not self.waited_for:
            return []
        node = self._node
        # a node that died since its report no longer matches the stream: missing_links sees it
        with self._lock:
            reports = dict(self._reports)
        topics = {t for report in reports.values() for t in report.publishing}
        return missing_links(
            streamer=node.get_fully_qualified_name(),
            streams={publisher.topic_name: matched_peers(
                publisher.get_subscription_count(),
                _peers(node.get_subscriptions_info_by_topic(publisher.topic_name)))
                for publisher in self._publishers},
            waited_for=self.waited_for, reports=reports,
            subscribers={t: _peers(node.get_subscriptions_info_by_topic(t)) for t in topics})
