"""``railvib demo``: the graph end to end — stream, simulate, record, change Ks3, summarise
the bag.

Starts bag_recorder, vehicle_simulator (real time) and track_irregularity as separate processes
in an isolated ROS domain (railvib_ros.harness.graph_runner), streams ``duration_s`` of track,
sets ``elastic_layer_stiffness_n_per_m`` through the simulator's parameter service half-way,
stops everything with SIGINT and analyses the bag (railvib_ros.analysis.bag_summary, as
``railvib analyze``): one summary line per wheel and Ks3 segment, a CSV and a time-history PNG.
With ``--vehicles N`` a train of N cars (railvib_ros.protocol.graph.full_run: car1..carN, one
recorder, one bag), Ks3 set on every car, each car analysed. Defaults come from
``config/demo.yaml``.
"""
from __future__ import annotations

import argparse
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

from railvib_ros.analysis.bag_summary import write_bag_analysis
from railvib_ros.protocol import graph
from railvib_ros.cli.common import run_cli
from railvib_ros.config import config_path, Field, load_yaml, positive, validate
from railvib_ros.errors import RailvibError
from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.reconstruction import kernel

__all__ = ['DEMO_SCHEMA', 'GraphError', 'main', 'PROG']

PROG = 'railvib demo'
DEMO_SCHEMA = {
    'duration_s': Field(float, positive),
    'changed_stiffness_n_per_m': Field(float, positive),
    'output_dir': Field(str),
    'record_typed_topics': Field(bool),
    'vehicles': Field(int, positive),
}


class GraphError(RailvibError):
    """A node of the demo graph failed (exit code or timeout)."""


def _status_watcher(context, namespaces: list[str]):
    """Subscribe to the simulators' status; return (latest status per namespace, spinner)."""
    import rclpy
    from std_msgs.msg import String

    from railvib_ros.harness.graph_runner import Spinner

    node = rclpy.create_node('railvib_demo', context=context)
    latest: dict[str, dict] = {namespace: {} for namespace in namespaces}
    for namespace in namespaces:
        node.create_subscription(
            String, f'{namespace}{graph.STATUS_TOPIC}',
            lambda message, ns=namespace: latest[ns].update(json.loads(message.data)), 10)
    return latest, Spinner(node, poll_s=0.05)


def _steps_done(latest: dict[str, dict]) -> int:
    return min(status.get('steps', 0) for status in latest.values())


def _wait_for_steps(latest: dict[str, dict], steps: int, runner, timeout_s: float) -> None:
    from railvib_ros.harness.graph_runner import wait_until

    def reached() -> bool:
        for name, node in runner.nodes.items():
            if node.process.poll() is not None:
                raise GraphError(f'{name} exited with {node.process.returncode}: '
                                 f'{node.stderr().strip().splitlines()[-1:]}')
        return _steps_done(latest) >= steps

    try:
        wait_until(reached, timeout_s, poll_s=0.05)
    except TimeoutError:
        raise GraphError(f'the simulator reached {_steps_done(latest)} of {steps} steps in '
                         f'{timeout_s:.0f} s') from None


def _run(arguments: argparse.Namespace) -> int:
    from railvib_ros.harness.graph_runner import GraphRunner, set_parameters

    settings = validate(load_yaml(config_path('demo.yaml')), DEMO_SCHEMA,
                        source=str(config_path('demo.yaml')))
    duration_s = arguments.duration_s or settings['duration_s']
    stiffness = arguments.ks3 or settings['changed_stiffness_n_per_m']
    vehicles = arguments.vehicles or settings['vehicles']
    stamp = datetime.now(timezone.utc).strftime('%Y%m%d_%H%M%S')
    out = Path(arguments.output_dir or settings['output_dir']) / stamp
    bag = out / 'bag'
    simulation = load_vehicle_config().simulation
    # the last samples of the stream are the look-ahead of the rail reconstruction: no step
    # ends there
    steps = (int(round(duration_s / simulation.output_step_s))
             - kernel(simulation.rail_reconstruction).lookahead)
    with GraphRunner(log_dir=out / 'logs') as runner:
        context = runner.client_context()
        print(f'ROS domain {runner.domain_id}; logs in {out / "logs"}')
        run = graph.full_run(bag_path=str(bag), vehicles=vehicles)
        cars = [node.namespace for node in run if node.name == graph.SIMULATOR_NODE]
        latest, watcher = _status_watcher(context, cars)
        with watcher:
            # real-time pacing, from nodes.yaml; the stream starts once the simulator and the
            # recorder are matched to it and to each other (railvib_ros.protocol.readiness)
            runner.start_run(run, overrides={
                graph.RECORDER_NODE: {'record_typed_topics': settings['record_typed_topics']},
                graph.TRACK_NODE: {'duration_s': duration_s}})
            print(f'streaming {duration_s:g} s of track at 1 kHz to {vehicles} vehicle(s) ...')
            _wait_for_steps(latest, steps // 2, runner, timeout_s=duration_s + 60.0)
            for car in cars:
                (result,) = set_parameters(f'{car}/{graph.SIMULATOR_NODE}'.lstrip('/'),
                                           {graph.STIFFNESS_PARAMETER: stiffness}, 10.0,
                                           context=context)
                print(f'set Ks3 = {stiffness:g} N/m on {car or "the vehicle"} at step '
                      f'{latest[car].get("steps")}: '
                      + ('accepted' if result.successful else f'refused: {result.reason}'))
            _wait_for_steps(latest, steps, runner, timeout_s=duration_s + 60.0)
            statuses = {car: dict(status) for car, status in latest.items()}
        codes = runner.stop()
    print(f'exit codes: {codes}')
    for car, status in statuses.items():
        name = f'simulator {car}' if car else 'simulator'
        print(f'{name}: {status["steps"]} steps, {status["overruns"]} overrun '
              f'episodes, {status["skipped_deadlines"]} deadlines given up, '
              f'{status["starvations"]} input waits, lateness p50 '
              f'{status["lateness_p50_s"] * 1e3:.2f} ms p99 {status["lateness_p99_s"] * 1e3:.1f} '
              f'ms; stream chunks {status["chunks"]}')
    if any(codes.values()):
        raise GraphError(f'a node did not exit cleanly: {codes}')
    print(f'bag: {bag}')
    for car in cars:  # one analysis per vehicle, of its own step topic
        analysis = out / 'analysis' / car.strip('/') if car else out / 'analysis'
        print('\n'.join(write_bag_analysis(bag, analysis,
                                           topic=f'{car}{graph.STEP_TOPIC}')))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``demo``."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--duration-s', type=float, help='track time to stream (s)')
    parser.add_argument('--ks3', type=float, help='Ks3 set half-way (N/m)')
    parser.add_argument('--output-dir', help='where the run directory is created')
    parser.add_argument('--vehicles', type=int, help='cars of a train (default: demo.yaml)')
    return run_cli(PROG, _run, parser, argv)


if __name__ == '__main__':
    raise SystemExit(main())
