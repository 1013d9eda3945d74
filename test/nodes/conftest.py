"""Fixtures for the graph tests: the offline reference run and a probe on the graph."""
from __future__ import annotations

import importlib
import json
import signal
import sys
import time
from typing import Any, Callable, Iterator, Mapping

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMessage, ParameterValue, SetParametersResult
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray, String

from railvib_ros.protocol import graph
from railvib_ros.harness.graph_runner import (
    allocate_domain_id, graph_environment, Spinner, wait_until)
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel
from railvib_ros.model.outputs import RunResult
from railvib_ros.model.simulator import VehicleSimulator
from railvib_ros.model.wheel_inputs import wheel_inputs_from_samples
from railvib_ros.nodes.common import STREAM_QOS
from railvib_ros.nodes.parameters import node_defaults
from railvib_ros.track.presets import load_track_config
from railvib_ros.track.synthesis import RailProfileSynthesizer

CHUNK_SAMPLES = node_defaults(graph.TRACK_NODE)['chunk_samples']  # config/nodes.yaml


class Probe:
    """An rclpy node of the test process collecting step records and status messages.

    Its executor spins on a background thread for the whole test, so nothing is missed while
    the test blocks (e.g. in a parameter service call).
    """

    def __init__(self, node) -> None:
        self.node = node
        self.steps: list[np.ndarray] = []
        self.statuses: list[dict] = []
        self._step_subscription = node.create_subscription(
            Float64MultiArray, graph.STEP_TOPIC, lambda m: self.steps.append(np.array(m.data)),
            STREAM_QOS)
        node.create_subscription(String, graph.STATUS_TOPIC,
                                 lambda m: self.statuses.append(json.loads(m.data)), 10)
        self._clients: dict[str, AsyncParameterClient] = {}
        self._spinner = Spinner(node)

    def spin_also(self, node) -> None:
        """Spin another node of the test process (same context) with the probe's."""
        self._spinner.add(node)

    def close(self) -> None:
        """Stop spinning."""
        self._spinner.close()

    wait_until = staticmethod(wait_until)

    @staticmethod
    def wait(seconds: float) -> None:
        """Let ``seconds`` of wall time pass (callbacks keep running)."""
        time.sleep(seconds)

    def wait_connected(self, timeout_s: float = 30.0) -> None:
        """Wait until the step topic's publisher (the simulator) is matched to the probe.

        Start the stream only after this, or the first steps may pass before the match.
        """
        self.wait_until(lambda: self._step_subscription.get_publisher_count() > 0, timeout_s)

    def records(self) -> np.ndarray:
        """Step records received so far, (N, FIELD_COUNT)."""
        return np.array(list(self.steps))

    def set_parameter(self, node_name: str, name: str, value: object,
                      timeout_s: float = 10.0) -> SetParametersResult:
        """Set one parameter of a remote node through its standard parameter service.

        One client per remote node, kept for the test, so calls do not wait for discovery.
        """
        client = self._clients.get(node_name)
        if client is None:
            client = AsyncParameterClient(self.node, node_name)
            if not client.wait_for_services(timeout_sec=timeout_s):
                raise TimeoutError(f'{node_name} parameter services not found')
            self._clients[node_name] = client
        # a ParameterValue goes as it is (e.g. what `ros2 param set` builds from its text)
        message = value if isinstance(value, ParameterValue) else Parameter(
            name, value=value).get_parameter_value()
        future = client.set_parameters([ParameterMessage(name=name, value=message)])
        self.wait_until(future.done, timeout_s)
        return future.result().results[0]


@pytest.fixture
def probe(ros_node) -> Iterator[Probe]:
    probe = Probe(ros_node)
    try:
        yield probe
    finally:
        probe.close()


def offline_run(*, sample_count: int, seed: int | None = None,
                stiffness_change: tuple[int, float] | None = None,
                track_preset: str | None = None, substeps: int = 1,
                chunk_samples: int = CHUNK_SAMPLES, ramp_s: float = 0.0,
                scheme: str = '', start_m: float = 0.0, track_support: str = '') -> RunResult:
    """The core's run on the default vehicle preset, fed exactly as the generator streams.

    Args:
        sample_count: number of stream samples (``substeps`` of them per 1 ms step).
        seed: track seed override (``None``: the preset's).
        stiffness_change: (output steps taken before Ks3 changes, new Ks3 in N/m).
        ramp_s: the change's ramp (``stiffness_ramp_s``).
        track_preset: track preset (``None``: the default).
        substeps: sub-steps per output step, one stream sample each when > 1.
        chunk_samples: samples per generator message.
        scheme: named scheme of vehicle.yaml ('' = the default settings).
        start_m: track position of the first sample, where the fade-in starts
            (``start_position_m``).
        track_support: track support of vehicle.yaml ('' = the default).
    """
    vehicle = load_vehicle_config()
    params = vehicle.preset(track_support=track_support or None)
    synthesizer = RailProfileSynthesizer.from_preset(load_track_config().preset(track_preset),
                                                     seed=seed, fade_in_start_m=start_m)
    stream = synthesizer.stream(start_m=start_m)
    chunks = [stream.next_chunk(chunk_samples) for _ in range(sample_count // chunk_samples)]
    positions, left, right = (np.concatenate([c[i] for c in chunks]) for i in (1, 2, 3))
    settings = vehicle.settings(scheme=scheme, substeps=substeps)
    rail = wheel_inputs_from_samples(params, positions, left, right,
                                     kernel=kernel(settings.rail_reconstruction))
    if substeps > 1:
        rail = rail.reshape(-1, substeps, rail.shape[1])
    simulator = VehicleSimulator(params=params, settings=settings,
                                 input_samples_per_step=substeps)
    simulator.start_on_rail(rail[0] if substeps == 1 else rail[0][0])
    # like the node on a stream that ends (duration_s): the last steps on the continued rail
    if stiffness_change is None:
        return simulator.run(rail)
    step, stiffness = stiffness_change
    first = simulator.run(rail[:step + simulator.lookahead_steps], flush=False)
    simulator.set_elastic_layer(stiffness_n_per_m=stiffness, ramp_s=ramp_s)
    second = simulator.run(rail[step + simulator.lookahead_steps:])
    return RunResult(*(np.concatenate([a, b]) for a, b in zip(
        (first.time_s, first.hub_acceleration_m_per_s2, first.contact_force_n,
         first.contact_lost, first.floor_acceleration_m_per_s2),
        (second.time_s, second.hub_acceleration_m_per_s2, second.contact_force_n,
         second.contact_lost, second.floor_acceleration_m_per_s2))))


@pytest.fixture
def offline() -> Callable[..., RunResult]:
    return offline_run


@pytest.fixture
def recorded_counts() -> Callable[..., dict[str, int]]:
    """Messages per topic a running recorder has put on disk: ``recorded_counts(bag_path)``."""
    from railvib_ros.recording import recorded_counts as counts

    return counts


def node_arguments(parameters: Mapping[str, Any] | None = None) -> list[str]:
    """The ROS arguments GraphRunner.start gives a node: the parameters file, ``-p`` overrides
    (values as JSON)."""
    argv = ['--ros-args', '--params-file', str(graph.parameters_file())]
    for name, value in (parameters or {}).items():
        argv += ['-p', f'{name}:={json.dumps(value)}']
    return argv


StartUp = Callable[..., tuple[int, list[str]]]


@pytest.fixture
def start_up(monkeypatch, capfd) -> Iterator[StartUp]:
    """``start_up(node_name, parameters, arguments=None, **environment)``: the node's entry
    point (its module's ``main``: ``run_node`` of the node class, as the executable runs it)
    called in the test process with the command line GraphRunner.start gives it (or
    ``arguments`` after the program name), in a leased domain; returns the exit code and the
    lines written to stderr. For configurations that stop the start-up: a node that starts
    fails the test instead of spinning. One process per node checks the same in the
    executable (the ``..._process`` tests)."""
    import rclpy

    from railvib_ros.nodes import common

    lease = allocate_domain_id()
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    for name, value in graph_environment(lease.domain_id, base={}).items():
        monkeypatch.setenv(name, value)

    def spun(executor) -> None:
        raise AssertionError('the node started: its configuration was taken')

    monkeypatch.setattr(common, 'spin_until_shutdown', spun)

    def start(node_name: str, parameters: Mapping[str, Any] | None = None, *,
              arguments: list[str] | None = None, **environment: str) -> tuple[int, list[str]]:
        spec = graph.NODES[node_name]
        argv = [spec.executable] + (node_arguments(parameters) if arguments is None
                                    else arguments)
        with monkeypatch.context() as patch:
            patch.setattr(sys, 'argv', argv)
            for name, value in environment.items():
                patch.setenv(name, value)
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, [])  # run_node blocks SIGINT
            capfd.readouterr()
            try:
                code = importlib.import_module(spec.module).main()
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)
                rclpy.try_shutdown()
        return code, capfd.readouterr().err.strip().splitlines()

    try:
        yield start
    finally:
        lease.release()
