"""Graph benchmark: track_irregularity -> vehicle_simulator -> bag_recorder over real DDS.

Starts the three node executables with :class:`railvib_ros.harness.graph_runner.GraphRunner` (own
ROS domain): recorder, simulator, then the generator, which streams once both are ready
(``wait_for_nodes``: matched with it and with each other, railvib_ros.protocol.readiness). A probe
node in this process listens to ``/railvib/vehicle/status``. Stop is SIGINT through
``GraphRunner.stop()`` (reverse start order: generator, simulator, recorder); every exit
code must be 0.

Cases (``--cases``, comma-separated):

- ``rt`` / ``rt-typed``: ``pacing: realtime``, ``publish_per_wheel: true``, ``--seconds`` of
  track (default 60). The recorder records the default topics (step + irregularity), or all 17
  output topics plus the stream (``rt-typed``: ``record_typed_topics: true``).
- ``ls<R>`` (e.g. ``ls5``; ``ls0``: as fast as flow control lets it, railvib_ros.protocol.flow):
  ``pacing: lockstep``, generator ``rate_scale: R``, ``--lockstep-track-s`` of track (default
  20), per-wheel topics published (to their subscribers), recorder on the default topics;
  ``ls<R>-typed``: the recorder on all 17 outputs too. Reports model seconds per wall second
  and whether the bag has every step.
- ``-steps`` after either (``ls0-steps``): the recorder takes every step message
  (``step_records_from: step``) and the simulator publishes no batches (``batch_steps: 0``),
  the path before the recorder took the step records in batches (the default).
- ``-impacts`` after either (``rt-impacts``): the run of ``impacts:=true`` (Hertz contact,
  10 sub-steps a step, each fed its own sample: the stream at 10 kHz) on the track preset
  ``fra_class_6_joint`` (a 4 mrad dipped joint at 90 m) with a deep dip added (2 mm over
  0.3 m at 70 m: the wheels lose contact, re-contact at ~7 P0); the axles cross them 3-5 s
  into the stream (``--seconds 10`` covers them). Also reported for every case: the steps flagged
  ``under_sampled``, the steps a wheel was off the rail, the largest contact force.

Measured per case: step rate (step-index span / receive-time span of the fed steps in the bag),
the simulator's counters from its final status (logged at exit), CPU % of each process from
``/proc/<pid>/stat`` (utime + stime, sampled every 50 ms, interpolated at the bag's first and
last step), the whole machine's busy % over the same window (``/proc/stat``; what is not ours
is other jobs), bag messages per topic against the steps, the largest backlog (stream
samples received by the recorder minus steps done), and the host's own wake lateness: p99 of a
plain process beside the graph sleeping to deadlines at the simulator's wake period (1 ms with a
per-step subscriber, else ``tick_steps``), the floor of the simulator's lateness. Results:
docs/benchmarks.md.

Usage: ``.venv/bin/python benchmarks/bench_graph.py [--seconds 60] [--cases rt,rt-typed,ls5]
[--keep DIR]``.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from railvib_ros.protocol import graph
from railvib_ros.protocol.step_record import decode_records, FIELD_COUNT

SAMPLE_RATE_HZ = 1000.0  # one stream sample per 1 ms step (track preset)
CONNECT_TIMEOUT_S = 30.0
STALL_TIMEOUT_S = 8.0
"""Lock-step: give up waiting when the step count has not moved for this long (s)."""
FINAL_STATUS = re.compile(r'final status: (\{.*\})')


def cpu_seconds(pid: int) -> float:
    """Return user + system CPU time (s) of process ``pid`` from ``/proc/<pid>/stat``."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def machine_ticks() -> tuple[int, int]:
    """Return (busy, total) jiffies of all CPUs from ``/proc/stat``."""
    values = [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
    idle = values[3] + values[4]  # idle + iowait
    total = sum(values[:8])  # guest time is already in user
    return total - idle, total


@dataclass(kw_only=True)
class CpuSampler:
    """Samples CPU seconds of the node processes and the machine's jiffies every ``period_s``.

    :meth:`cpu_pct` interpolates the samples at two wall-clock (``time.time``) instants, e.g.
    the bag's receive stamps of the first and last step, so the window is the run itself.
    """

    pids: dict[str, int]
    period_s: float = 0.05
    samples: list[tuple[float, dict[str, float], tuple[int, int]]] = field(
        default_factory=list)
    _stop: threading.Event = field(default_factory=threading.Event)

    def start(self) -> None:
        """Sample on a background thread until :meth:`close`."""
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                cpu = {name: cpu_seconds(pid) for name, pid in self.pids.items()}
            except (FileNotFoundError, ProcessLookupError, IndexError):
                return  # a process exited
            self.samples.append((time.time(), cpu, machine_ticks()))
            self._stop.wait(self.period_s)

    def close(self) -> None:
        """Stop sampling."""
        self._stop.set()
        self._thread.join(timeout=2.0)

    def cpu_pct(self, begin: float, end: float) -> tuple[dict[str, float], float]:
        """CPU % of one core per process, and the machine's busy % (of all cores × 100)."""
        times = np.array([s[0] for s in self.samples])

        def at(values: list[float], when: float) -> float:
            return float(np.interp(when, times, values))

        wall = end - begin
        pct = {}
        for name in self.pids:
            values = [s[1][name] for s in self.samples]
            pct[name] = 100 * (at(values, end) - at(values, begin)) / wall
        busy = [float(s[2][0]) for s in self.samples]
        total = [float(s[2][1]) for s in self.samples]
        machine = (100 * (os.cpu_count() or 1) * (at(busy, end) - at(busy, begin))
                   / max(1.0, at(total, end) - at(total, begin)))
        return pct, machine


HOST_SLEEPER = """
import signal, sys, time
period_s, until_s = float(sys.argv[1]), time.monotonic() + float(sys.argv[2])
wakes = []
signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
try:
    deadline = time.monotonic()
    while deadline < until_s:  # a benchmark that failed leaves no sleeper behind
        deadline += period_s
        remaining = deadline - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)
        wakes.append((time.time(), time.monotonic() - deadline))
finally:
    print('\\n'.join(f'{wall!r} {late!r}' for wall, late in wakes), flush=True)
"""
"""A plain process sleeping to absolute deadlines (no ROS, no work): the host's own wake
lateness beside the graph, the floor of the simulator's."""


@dataclass(kw_only=True)
class HostReference:
    """:data:`HOST_SLEEPER` run beside a case at the simulator's wake period."""

    period_s: float
    longest_s: float

    def start(self) -> None:
        """Start the sleeper process."""
        import subprocess
        import sys

        self._process = subprocess.Popen([sys.executable, '-c', HOST_SLEEPER,
                                          repr(self.period_s), repr(self.longest_s)],
                                         stdout=subprocess.PIPE,
                                         text=True)

    def lateness_s(self, begin: float, end: float) -> np.ndarray:
        """Stop the sleeper; its lateness (s) at wakes between wall times ``begin``, ``end``."""
        self._process.terminate()
        out, _ = self._process.communicate(timeout=10.0)
        wakes = np.array([line.split() for line in out.splitlines() if line],
                         dtype=float).reshape(-1, 2)
        inside = (wakes[:, 0] >= begin) & (wakes[:, 0] <= end)
        return wakes[inside, 1]


@dataclass(kw_only=True)
class Case:
    """One benchmark case: pacing, generator speed-up, track length, what is recorded."""

    name: str
    pacing: str
    rate_scale: float
    track_s: float
    record_typed: bool
    per_step_records: bool
    """The recorder takes the step topic's own messages and the simulator publishes no batches
    (``-steps``: the path before the recorder took the batches)."""
    impacts: bool = False
    """The run of ``impacts:=true`` over a dip and a dipped joint (``-impacts``)."""

    @property
    def chunk_samples(self) -> int:
        """Steps' samples per stream message (config/nodes.yaml, as the generator chooses;
        with ``impacts`` the messages carry as many steps, in 10x the samples)."""
        from railvib_ros.nodes.parameters import node_defaults

        defaults = node_defaults(graph.TRACK_NODE)
        return defaults['unpaced_chunk_samples' if self.rate_scale == 0 else 'chunk_samples']

    @property
    def track_preset(self) -> dict[str, Any]:
        """The generator's track preset: the default, or for impacts the preset's dipped
        joint and a deep dip before it (reference.CosineDip's: 2 mm over 0.3 m at 70 m; the
        wheels lose contact, re-contact at ~7 P0)."""
        return {'track_preset': 'fra_class_6_joint', 'defects': [
            'dip position_m=70 depth_m=0.002 length_m=0.3']} if self.impacts else {}

    @property
    def samples(self) -> int:
        """Stream samples = steps fed with input."""
        return int(round(self.track_s * SAMPLE_RATE_HZ))

    @property
    def wake_period_s(self) -> float:
        """How often the real-time simulator wakes: a step per wake while a per-step output
        has a subscriber (a recorder of the typed or the step topic), else ``tick_steps``
        (at most ``batch_steps``) of them (config/nodes.yaml)."""
        from railvib_ros.nodes.parameters import node_defaults
        from railvib_ros.runtime.simulator import wake_steps

        if self.record_typed or self.per_step_records:
            return 1.0 / SAMPLE_RATE_HZ
        defaults = node_defaults(graph.SIMULATOR_NODE)
        return wake_steps(defaults['tick_steps'], defaults['batch_steps']) / SAMPLE_RATE_HZ


@dataclass(kw_only=True)
class StatusProbe:
    """Collects the simulator's status messages on a background executor thread."""

    node: Any
    statuses: list[dict] = field(default_factory=list)
    received: list[float] = field(default_factory=list)

    def start(self) -> None:
        """Subscribe and spin until :meth:`close`."""
        from std_msgs.msg import String

        from railvib_ros.harness.graph_runner import Spinner

        self.node.create_subscription(String, graph.STATUS_TOPIC, self._on_status, 10)
        self._spinner = Spinner(self.node, poll_s=0.05)

    def _on_status(self, message: Any) -> None:
        self.statuses.append(json.loads(message.data))
        self.received.append(time.monotonic())

    def steps(self) -> int:
        """Steps in the latest status (0 before the first)."""
        return self.statuses[-1]['steps'] if self.statuses else 0

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self._spinner.close()
        self.node.destroy_node()


def read_bag(bag: Path) -> dict[str, Any]:
    """Per-topic counts, step rows (N, FIELD_COUNT), receive times (ns) of steps and chunks."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        wanted = [c for c in reader.connections
                  if c.topic in (graph.STEP_TOPIC, graph.IRREGULARITY_TOPIC)]
        rows, step_ns, chunk_ns = [], [], []
        for connection, timestamp, raw in reader.messages(connections=wanted):
            if connection.topic == graph.IRREGULARITY_TOPIC:
                chunk_ns.append(timestamp)
                continue
            # the record is the CDR payload's last FIELD_COUNT little-endian doubles; check
            # the shortcut against a full deserialisation once
            row = np.frombuffer(raw[-8 * FIELD_COUNT:], dtype='<f8')
            if not rows:
                message = reader.deserialize(raw, connection.msgtype)
                np.testing.assert_array_equal(np.asarray(message.data), row)
            rows.append(row)
            step_ns.append(timestamp)
    return {'counts': counts, 'rows': np.array(rows).reshape(-1, FIELD_COUNT),
            'step_ns': np.array(step_ns, dtype=np.int64),
            'chunk_ns': np.array(chunk_ns, dtype=np.int64)}


def run_case(case: Case, work: Path) -> dict[str, Any]:
    """Run one case in its own GraphRunner; return the measured figures."""
    import rclpy

    from railvib_ros.harness.graph_runner import GraphRunner, wait_until

    run = next(k for k in range(1, 1000) if not (work / f'bag_{case.name}_{k}').exists())
    bag = work / f'bag_{case.name}_{run}'  # a case may be given more than once
    result: dict[str, Any] = {'case': case.name}
    with GraphRunner(log_dir=work / f'logs_{case.name}_{run}') as runner:
        context = runner.client_context()
        probe = StatusProbe(node=rclpy.create_node(
            f'bench_graph_probe_{os.getpid()}', context=context,
            start_parameter_services=False))
        probe.start()
        procs = {graph.RECORDER_NODE: runner.start(graph.RECORDER_NODE, parameters={
            'bag_path': str(bag), 'record_typed_topics': case.record_typed,
            'step_records_from': 'step' if case.per_step_records else 'step_batch'})}
        full_run = graph.full_run_parameters(impacts=case.impacts)
        procs[graph.SIMULATOR_NODE] = runner.start(graph.SIMULATOR_NODE, parameters={
            'pacing': case.pacing, 'publish_per_wheel': True, **full_run[graph.SIMULATOR_NODE],
            **({'batch_steps': 0} if case.per_step_records else {})})
        procs[graph.TRACK_NODE] = runner.start(graph.TRACK_NODE, parameters={
            'duration_s': case.track_s, 'rate_scale': case.rate_scale,
            **full_run[graph.TRACK_NODE], **case.track_preset})
        sampler = CpuSampler(pids={name: p.process.pid for name, p in procs.items()})
        sampler.start()
        host = HostReference(period_s=case.wake_period_s,
                             longest_s=case.track_s / (case.rate_scale or 1.0) * 3 + 200)
        host.start()
        try:
            wait_until(lambda: probe.steps() > 0, CONNECT_TIMEOUT_S)
        except TimeoutError:
            raise RuntimeError(f'{case.name}: no step within {CONNECT_TIMEOUT_S} s') from None
        # wait until the whole stream is consumed (or, lock-step, until progress stops)
        progress = {'steps': 0, 'at': time.monotonic()}

        def consumed() -> bool:
            steps = probe.steps()
            if steps != progress['steps']:
                progress.update(steps=steps, at=time.monotonic())
            return (steps >= case.samples
                    or time.monotonic() - progress['at'] > STALL_TIMEOUT_S)

        with contextlib.suppress(TimeoutError):  # the figures then show how far it got
            wait_until(consumed, case.track_s / (case.rate_scale or 1.0) * 3 + 60, poll_s=0.05)
        if case.pacing == 'realtime':
            time.sleep(0.5)  # let the recorder drain; trailing starved steps are told apart
        sampler.close()
        codes = runner.stop()
        stderr = {name: p.stderr() for name, p in procs.items()}
        probe.close()
    result['exit_codes'] = codes
    result['tracebacks'] = [name for name, text in stderr.items() if 'Traceback' in text]
    found = FINAL_STATUS.findall(stderr[graph.SIMULATOR_NODE])
    result['final_status'] = json.loads(found[-1]) if found else {}
    result['max_queued_samples'] = max((s['queued_samples'] for s in probe.statuses), default=0)
    result.update(analyse_bag(read_bag(bag), case, result['final_status']))
    begin, end = result.pop('window')
    result['cpu_pct'], result['machine_busy_pct'] = sampler.cpu_pct(begin, end)
    host_lateness_s = host.lateness_s(begin, end)
    result['host_lateness_p99_s'] = float(np.percentile(host_lateness_s, 99))
    return result


def analyse_bag(data: dict[str, Any], case: Case, status: dict[str, Any]) -> dict[str, Any]:
    """Step rate, starvation, backlog and per-topic loss from the bag's contents.

    Two simulator versions are understood: ``starved`` = a step on held rail (status
    ``starved_steps``), or ``starved`` = the first step after waiting for input (status
    ``starvations``, ``starved_s``: every step is fed).
    """
    records = decode_records(data['rows'])
    receive_s = data['step_ns'] * 1e-9
    waits = 'starvations' in status
    fed = np.arange(len(records.starved)) if waits else np.flatnonzero(~records.starved)
    index = records.step_index
    out: dict[str, Any] = {'bag_counts': data['counts'], 'bag_steps': len(index),
                           'fed_steps': int(fed.size)}
    out['steps_contiguous'] = bool(len(index) and np.array_equal(
        index, np.arange(1, len(index) + 1)))
    if fed.size < 2:
        raise RuntimeError(f'{case.name}: fewer than two fed steps in the bag')
    first, last = fed[0], fed[-1]
    span = receive_s[last] - receive_s[first]
    out['window'] = (float(receive_s[first]), float(receive_s[last]))
    out['rate_steps_per_s'] = float((index[last] - index[first]) / span)
    out['span_s'] = float(span)
    # starvation inside the stream (not the wait after its end): flagged steps
    out['starved_in_stream'] = int(records.starved[first:last + 1].sum() if waits
                                   else records.starved[first:last].sum())
    # worst gap between consecutive step receptions (the host stalls show up here)
    out['max_receive_gap_ms'] = float(np.diff(receive_s[first:last + 1]).max() * 1e3)
    out['every_sample_stepped'] = out['fed_steps'] == case.samples
    out['under_sampled_steps'] = int(records.under_sampled.sum())
    out['contact_lost_steps'] = int(records.contact_lost.any(axis=1).sum())
    out['max_contact_force_kn'] = float(records.contact_force_n.max() / 1e3)
    chunks = data['chunk_ns'] * 1e-9
    out['stream_chunks_in_bag'] = data['counts'].get(graph.IRREGULARITY_TOPIC, 0)
    out['stream_chunks_expected'] = -(-case.samples // case.chunk_samples)
    # backlog seen by the recorder: samples received minus steps done, at each step
    received = np.searchsorted(np.sort(chunks), receive_s[fed], side='right') * case.chunk_samples
    out['max_backlog_samples'] = int(max(0, (received - (index[fed] - index[first] + 1)).max()))
    typed = [data['counts'].get(t, 0) for t in graph.TYPED_TOPICS]
    out['typed_missing_max'] = (max(out['bag_steps'] - c for c in typed)
                                if case.record_typed else None)
    out['typed_missing_total'] = (sum(out['bag_steps'] - c for c in typed)
                                  if case.record_typed else None)
    return out


def parse_case(name: str, seconds: float, lockstep_track_s: float) -> Case:
    """``rt`` | ``ls<rate_scale>``, each optionally with ``-typed`` and/or ``-steps`` →
    :class:`Case`."""
    base, *suffixes = name.split('-')
    flags = {'record_typed': 'typed' in suffixes, 'per_step_records': 'steps' in suffixes,
             'impacts': 'impacts' in suffixes}
    known = set(suffixes) <= {'typed', 'steps', 'impacts'}
    if known and base == 'rt':
        return Case(name=name, pacing='realtime', rate_scale=1.0, track_s=seconds, **flags)
    if known and base.startswith('ls'):
        return Case(name=name, pacing='lockstep', rate_scale=float(base[2:]),
                    track_s=lockstep_track_s, **flags)
    raise argparse.ArgumentTypeError(f'unknown case {name!r} (rt or ls<rate_scale>, with '
                                     '-typed, -steps and/or -impacts)')


def format_row(result: dict[str, Any], case: Case) -> list[str]:
    """One table row of the compact summary."""
    status = result['final_status']
    cpu = result['cpu_pct']
    codes = result['exit_codes']
    typed = result['typed_missing_max']
    if 'starvations' in status:
        starved = (f'{status["starvations"]}/{status["starved_s"]:.2f}s/'
                   f'{result["starved_in_stream"]}')
    else:
        starved = f'{status.get("starved_steps", "?")}/-/{result["starved_in_stream"]}'
    return [
        case.name,
        f'{result["rate_steps_per_s"]:.1f}',
        f'{result["rate_steps_per_s"] / SAMPLE_RATE_HZ:.2f}',
        str(status.get('overruns', '?')),
        str(status.get('skipped_deadlines', '?')),
        starved,
        str(status.get('dropped_samples', '?')),
        f'{status.get("lateness_p50_s", float("nan")) * 1e6:.0f}',
        f'{status.get("lateness_p99_s", float("nan")) * 1e3:.1f}',
        f'{result["host_lateness_p99_s"] * 1e3:.1f}',
        f'{result["max_receive_gap_ms"]:.0f}',
        f'{cpu[graph.TRACK_NODE]:.0f}/{cpu[graph.SIMULATOR_NODE]:.0f}/'
        f'{cpu[graph.RECORDER_NODE]:.0f}',
        # the simulator's CPU per step: model, wheel inputs and every publish of the step
        f'{cpu[graph.SIMULATOR_NODE] / 100 / result["rate_steps_per_s"] * 1e6:.0f}',
        f'{result["machine_busy_pct"]:.0f}',
        f'{result["bag_steps"]}/{status.get("steps", "?")}/{case.samples}',
        f'{result["stream_chunks_in_bag"]}/{result["stream_chunks_expected"]}',
        '-' if typed is None else f'{typed}/{result["typed_missing_total"]}',
        str(result['max_backlog_samples']),
        f'{result["under_sampled_steps"]}/{result["contact_lost_steps"]}/'
        f'{result["max_contact_force_kn"]:.0f}',
        'ok' if set(codes.values()) == {0} and not result['tracebacks'] else
        ','.join(f'{n[:3]}={c}' for n, c in codes.items()) + ' ' + ','.join(result['tracebacks']),
    ]


HEADER = ['case', 'steps/s', 'x RT', 'overruns', 'skipped', 'starv n/s/in-bag', 'dropped',
          'late p50 us', 'late p99 ms', 'host p99 ms', 'max gap ms', 'CPU% trk/sim/rec',
          'sim CPU us/step', 'machine %',
          'steps bag/sim/stream', 'chunks bag/sent', 'typed lost max/sum', 'max backlog',
          'usamp/lost/Fmax kN', 'exit']


def main() -> int:
    """Run the chosen cases; print a compact table (and the raw figures with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='track (= wall) seconds of the real-time cases (default 60)')
    parser.add_argument('--cases', default='rt,rt-typed,ls2,ls5,ls10,ls20',
                        help='comma-separated: rt, rt-typed, ls<rate_scale> (default %(default)s)')
    parser.add_argument('--lockstep-track-s', type=float, default=20.0,
                        help='track seconds streamed in the lock-step cases (default 20)')
    parser.add_argument('--keep', type=Path, default=None,
                        help='keep bags and node logs in this directory')
    parser.add_argument('--json', action='store_true', help='also print each result as JSON')
    args = parser.parse_args()
    cases = [parse_case(name, args.seconds, args.lockstep_track_s)
             for name in args.cases.split(',') if name]
    rows: list[list[str]] = []
    with tempfile.TemporaryDirectory(prefix='bench_graph_') as temporary:
        work = args.keep or Path(temporary)
        for case in cases:
            result = run_case(case, work)
            rows.append(format_row(result, case))
            if args.json:
                print(json.dumps(result, default=str), flush=True)
            print(' | '.join(rows[-1]), flush=True)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADER)]
    print()
    print('| ' + ' | '.join(h.ljust(w) for h, w in zip(HEADER, widths)) + ' |')
    print('| ' + ' | '.join('-' * w for w in widths) + ' |')
    for row in rows:
        print('| ' + ' | '.join(c.ljust(w) for c, w in zip(row, widths)) + ' |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
