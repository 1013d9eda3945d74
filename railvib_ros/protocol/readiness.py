"""The start-up handshake: the stream starts when every node it must reach is ready.

DDS discovery takes a while, and a volatile reliable topic delivers a message only to readers
that were matched when it was written: a stream that starts before its consumers are matched
loses its first samples, a recorder matched late loses the first steps. So every railvib node
reports, on a latched topic (:data:`railvib_ros.protocol.graph.READY_TOPIC`), which peers its
subscriptions and publishers are matched with (:class:`ReadyReport`), and the generator starts
streaming only when, for every node it waits for, each link among those nodes is matched at
*both* ends (:func:`missing_links`): the generator's publisher with the node's subscription
(if it subscribes to the stream), and every publisher of a waited-for node with the
subscription of every other waited-for node on that topic (the simulator's step output with the
recorder's input). No ROS import: the ROS side is :mod:`railvib_ros.nodes.readiness`.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Iterable, Mapping

__all__ = ['endpoint_name', 'matched_peers', 'missing_links', 'ReadyReport']


@dataclass(frozen=True, kw_only=True)
class ReadyReport:
    """What one node is matched with: topic → fully qualified names of the peer nodes."""

    node: str
    subscribed: Mapping[str, tuple[str, ...]]
    """Per subscribed topic, the publishing nodes this node's subscription is matched with."""
    publishing: Mapping[str, tuple[str, ...]]
    """Per published topic, the subscribing nodes this node's publisher is matched with."""

    def encode(self) -> str:
        """The report as JSON (the ``data`` of a std_msgs/String)."""
        return json.dumps({'node': self.node, 'subscribed': self.subscribed,
                           'publishing': self.publishing}, sort_keys=True)

    @classmethod
    def decode(cls, text: str) -> ReadyReport:
        """Parse :meth:`encode`'s JSON.

        Raises:
            ValueError: not a report.
        """
        try:
            document = json.loads(text)
            return cls(node=str(document['node']), subscribed={
                str(topic): tuple(map(str, peers))
                for topic, peers in document['subscribed'].items()}, publishing={
                str(topic): tuple(map(str, peers))
                for topic, peers in document['publishing'].items()})
        except (ValueError, KeyError, TypeError, AttributeError) as error:
            raise ValueError(f'not a ready report: {error}') from None


def endpoint_name(namespace: str, name: str) -> str:
    """Fully qualified node name (``/ns/name``) from a namespace and a node name."""
    return f'{namespace.rstrip("/")}/{name}'


def matched_peers(matched_count: int, known_peers: Iterable[str]) -> tuple[str, ...]:
    """The peer nodes an endpoint is matched with, as far as it can tell.

    DDS gives the count of matched endpoints, the ROS graph the nodes of the endpoints seen on
    the topic. When the count covers all of them, all are matched; otherwise which ones are is
    not known, and none is claimed (the handshake then waits a little longer).
    """
    peers = tuple(sorted(set(known_peers)))
    return peers if matched_count >= len(peers) else ()


def missing_links(*, streamer: str, streams: Mapping[str, Iterable[str]],
                  waited_for: Iterable[str], reports: Mapping[str, ReadyReport],
                  subscribers: Mapping[str, Iterable[str]]) -> list[str]:
    """Why the stream cannot start yet; empty when every waited-for node is ready.

    Args:
        streamer: fully qualified name of the streaming node.
        streams: the topics it streams on, each with the nodes its publisher is matched with
            (:func:`matched_peers`); a waited-for node that subscribes to one must be matched
            on it both ways.
        waited_for: fully qualified names of the nodes to wait for.
        reports: the latest report of every node, by name.
        subscribers: per topic, the nodes subscribed to it (the streamer's graph view).
    """
    waited = sorted(set(waited_for))
    matched = {topic: set(nodes) for topic, nodes in streams.items()}
    missing = []
    for node in waited:
        report = reports.get(node)
        if report is None:
            missing.append(f'{node}: no ready report (not started?)')
            continue
        for stream_topic, stream_matched in matched.items():
            if stream_topic in report.subscribed and (
                    node not in stream_matched
                    or streamer not in report.subscribed[stream_topic]):
                missing.append(f'{node}: {stream_topic} not matched both ways')
        for topic, peers in report.publishing.items():
            for reader in waited:
                if reader == node or reader not in set(subscribers.get(topic, ())):
                    continue
                reader_report = reports.get(reader)
                if reader not in peers or reader_report is None or node not in (
                        reader_report.subscribed.get(topic, ())):
                    missing.append(f'{node} -> {reader}: {topic} not matched both ways')
    return missing
