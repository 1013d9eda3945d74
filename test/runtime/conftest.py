"""The simulator's runtime without ROS: its own ports, a clock the test moves."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from railvib_ros.model.follower import FollowedStep
from railvib_ros.nodes.parameters import node_defaults
from railvib_ros.protocol.graph import SIMULATOR_NODE
from railvib_ros.runtime.simulator import build_runtime, load_model, SimulatorRuntime


@dataclass
class FakeClock:
    """A monotonic clock (s) that moves only when slept on."""

    now_s: float = 0.0

    def __call__(self) -> float:
        return self.now_s

    def sleep(self, seconds: float) -> None:
        self.now_s += max(seconds, 0.0)


@dataclass
class RecordingPorts:
    """The node's side of the runtime: keeps what would be published."""

    clock: FakeClock
    steps: list[FollowedStep] = field(default_factory=list)
    records: list[np.ndarray] = field(default_factory=list)
    stamps_ns: list[int] = field(default_factory=list)
    batches: list[np.ndarray] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    ros_clock_offset_ns: int = 0
    per_step_readers: bool = True   # a subscriber of a per-step output (else: ticks)
    waits: int = 0                  # waiting() calls: 0.1 s each of waiting for input

    def missing_peers(self) -> list[str]:
        return []

    def outputs_matched(self) -> bool:
        return True

    def per_step_subscribed(self) -> bool:
        return self.per_step_readers

    def publish_step(self, step: FollowedStep, record: np.ndarray, stamp_ns: int) -> None:
        self.steps.append(step)
        self.records.append(record.copy())
        self.stamps_ns.append(stamp_ns)

    def publish_batch(self, records: np.ndarray) -> None:
        self.batches.append(records.copy())

    def waiting(self) -> None:
        self.waits += 1

    def ros_now_ns(self) -> int:
        return self.ros_clock_offset_ns + int(self.clock() * 1e9)

    def warn(self, message: str, *, key: str | None = None, period_s: float = 1.0) -> None:
        self.warnings.append(message)


def make_runtime(runtime_args: dict[str, Any] | None = None, *,
                 stiffness_n_per_m: float | None = None,
                 **overrides: Any) -> tuple[SimulatorRuntime, RecordingPorts, FakeClock]:
    """The runtime of the simulator's config/nodes.yaml parameters (with ``overrides``;
    ``runtime_args``: more of SimulatorRuntime's arguments; the preset's Ks3 or
    ``stiffness_n_per_m``), its ports and its clock."""
    values = {**node_defaults(SIMULATOR_NODE), **overrides}
    _, params, settings = load_model(values)
    params = params.with_elastic_layer(stiffness_n_per_m=stiffness_n_per_m)
    clock = FakeClock()
    ports = RecordingPorts(clock)
    runtime = build_runtime(values, params, settings, ports=ports, clock_s=clock,
                            sleep=clock.sleep, **(runtime_args or {}))
    return runtime, ports, clock


@pytest.fixture(scope='session')
def runtime_factory():
    """make_runtime: (runtime, its recording ports, its clock) of nodes.yaml + overrides."""
    return make_runtime


@pytest.fixture(scope='session')
def chunk_messages():
    """make_chunks: chunks (labels, sizes, data) of a smooth rail as the generator sends them."""
    return make_chunks


def make_chunks(count: int, *, chunk_samples: int = 10, stream_id: str = 'a',
                rate_hz: float = 1000.0, speed_m_per_s: float = 20.0, first_index: int = 0,
                amplitude_m: float = 1e-4, last: bool = False) -> list[tuple]:
    """``count`` chunks (labels, sizes, data) of a smooth 5 Hz rail, as the generator sends
    them; ``last``: the final chunk ends the stream."""
    from railvib_ros.protocol.stream import chunk_layout, encode_chunk

    messages = []
    for number in range(count):
        first = first_index + number * chunk_samples
        index = first + np.arange(chunk_samples)
        position_m = index * speed_m_per_s / rate_hz
        height_m = amplitude_m * np.sin(2 * np.pi * 5.0 * index / rate_hz)
        layout = chunk_layout(chunk_samples, stream_id=stream_id, rate_hz=rate_hz,
                              ends_stream=last and number == count - 1)
        messages.append(([d[0] for d in layout], [d[1] for d in layout],
                         encode_chunk(first, position_m, height_m, -height_m)))
    return messages


def feed_and_step(runtime: SimulatorRuntime, messages: list[tuple]) -> None:
    """Each message in, then every whole step queued, as the stepping thread takes them (it
    starts once the first sample is in)."""
    for message in messages:
        runtime.put_chunk(*message)
        if not runtime.started:
            runtime.wait_to_start()
        while not runtime.inputs.short_of_a_step():
            runtime.cycle()


@pytest.fixture(scope='session')
def feed():
    """feed_and_step(runtime, messages)."""
    return feed_and_step
