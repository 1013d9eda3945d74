"""Run the graph's node executables as separate processes in an isolated ROS 2 domain.

Used by the demo and by the pytest fixtures (``test/conftest.py``), since ``launch`` and
``launch_testing`` are not available from PyPI. Each :class:`GraphRunner` leases its own
``ROS_DOMAIN_ID`` (1 … 101, first candidate derived from the pid, held by an ``flock`` on a lock
file so concurrent runners and test runs on one machine never share a domain) and sets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. Node stdout/stderr go to files; :meth:`stop` sends
SIGINT and returns the exit codes.
"""
from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, Callable, Mapping, Sequence

from railvib_ros.protocol import graph

if TYPE_CHECKING:  # rclpy is imported where it is used: the module loads without a ROS install
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.publisher import Publisher

__all__ = ['allocate_domain_id', 'CLIENT_NODE', 'DOMAIN_ID_MAX', 'DOMAIN_ID_MIN',
           'DOMAIN_REUSE_S', 'DomainLease',
           'graph_environment', 'GraphRunner', 'LOCK_DIR', 'NodeProcess', 'resolve_command',
           'set_parameters', 'Spinner', 'STOP_SIGNALS', 'STOP_TIMEOUT_S', 'wait_for_node',
           'wait_for_subscribers', 'wait_until']

DOMAIN_ID_MIN = 1
DOMAIN_ID_MAX = 101
"""Domain ids handed out (inclusive); 0 is left to interactive use, > 101 clashes with the
ephemeral port range on Linux."""

LOCK_DIR = Path(tempfile.gettempdir()) / 'railvib_ros_domains'
DOMAIN_REUSE_S = 30.0
"""A released domain id is leased again only after this long (s): a process killed in it stays
in the others' graph views until its DDS participant's lease runs out (Fast DDS: 20 s), and a
next run there would see it as a node that does not match."""
CLIENT_NODE = 'railvib_test_client'
"""Name of a test's own rclpy node on the graph: a generator started with ``wait_for_nodes``
naming it waits for it (give the node a :class:`railvib_ros.nodes.readiness.ReadinessReporter`)."""
STOP_TIMEOUT_S = 10.0
STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


@dataclass(frozen=True, kw_only=True)
class DomainLease:
    """A ROS_DOMAIN_ID held exclusively until :meth:`release` (or process exit)."""

    domain_id: int
    lock_file: IO[bytes]

    def release(self) -> None:
        """Give the domain id back (idempotent); the file's content marks when."""
        if not self.lock_file.closed:
            os.ftruncate(self.lock_file.fileno(), 0)
            self.lock_file.write(f'released {time.time()!r}\n'.encode())
            self.lock_file.flush()
            fcntl.flock(self.lock_file, fcntl.LOCK_UN)
            self.lock_file.close()


def allocate_domain_id(*, first: int | None = None,
                       reuse_after_s: float = DOMAIN_REUSE_S) -> DomainLease:
    """Lease a free domain id, trying ``first`` (default: from the pid) and then upwards, cyclic;
    one released less than ``reuse_after_s`` ago only if no other is free.

    Raises:
        RuntimeError: if all ids in ``DOMAIN_ID_MIN … DOMAIN_ID_MAX`` are leased.
    """
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    span = DOMAIN_ID_MAX - DOMAIN_ID_MIN + 1
    start = (os.getpid() if first is None else first - DOMAIN_ID_MIN) % span
    recent: list[tuple[float, int]] = []  # (released at, id) of the free but recent ones
    for offset in range(span):
        domain_id = DOMAIN_ID_MIN + (start + offset) % span
        lease = _try_lease(domain_id)
        if lease is None:
            continue
        released_at = _released_at(lease)
        if time.time() - released_at >= reuse_after_s:
            return lease
        lease.lock_file.close()  # closing drops the lock
        recent.append((released_at, domain_id))
    for _, domain_id in sorted(recent):  # the longest released first
        if (lease := _try_lease(domain_id)) is not None:
            return lease
    raise RuntimeError(f'all ROS domain ids {DOMAIN_ID_MIN}..{DOMAIN_ID_MAX} are in use')


def _try_lease(domain_id: int) -> DomainLease | None:
    lock_file = (LOCK_DIR / f'{domain_id}.lock').open('ab')
    try:
        fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock_file.close()
        return None
    return DomainLease(domain_id=domain_id, lock_file=lock_file)


def _released_at(lease: DomainLease) -> float:
    # 'released <time>' (DomainLease.release); never released (or unreadable): long ago
    text = (LOCK_DIR / f'{lease.domain_id}.lock').read_text(errors='replace').split()
    try:
        return float(text[1]) if text[:1] == ['released'] else 0.0
    except (IndexError, ValueError):
        return 0.0


def graph_environment(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Return ``base`` (default ``os.environ``) with the isolation and logging variables set."""
    env = dict(os.environ if base is None else base)
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated; conflicts with the discovery range
    env.update({
        'ROS_DOMAIN_ID': str(domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_STATIC_PEERS': '',
        'PYTHONUNBUFFERED': '1',
        'RCUTILS_COLORIZED_OUTPUT': '0',
    })
    return env


def resolve_command(spec: graph.NodeSpec) -> list[str]:
    """Return the argv that starts ``spec``'s executable.

    Looks in ``<sys.prefix>/bin`` (``pip install [-e] .`` in a venv), then
    ``<prefix>/lib/railvib_ros`` for ``sys.prefix`` and every ``AMENT_PREFIX_PATH`` entry
    (colcon install), then falls back to ``<python> -m <module>``.
    """
    prefixes = [sys.prefix] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(
        os.pathsep) if p]
    directories = [Path(sys.prefix) / 'bin'] + [
        Path(prefix) / 'lib' / graph.PACKAGE_NAME for prefix in prefixes]
    for directory in directories:
        found = shutil.which(spec.executable, path=str(directory))
        if found:
            return [found]
    return [sys.executable, '-m', spec.module]


@dataclass(kw_only=True)
class NodeProcess:
    """One started node: its spec, how it was started, its process and log files;
    ``returncode`` once stopped."""

    spec: graph.NodeSpec
    process: subprocess.Popen[bytes]
    stdout_path: Path
    stderr_path: Path
    namespace: str = ''
    parameters: Mapping[str, Any] = field(default_factory=dict)
    ros_args: Sequence[str] = ()
    returncode: int | None = None

    def stderr(self) -> str:
        """Return what the node wrote to stderr so far."""
        return self.stderr_path.read_text(encoding='utf-8', errors='replace')

    def stdout(self) -> str:
        """Return what the node wrote to stdout so far."""
        return self.stdout_path.read_text(encoding='utf-8', errors='replace')


@dataclass(kw_only=True)
class GraphRunner:
    """Start graph nodes as processes in a leased domain; stop them with SIGINT.

    Use as a context manager; leaving it stops the nodes, shuts down client contexts and
    releases the domain. ``params_file`` defaults to
    :func:`railvib_ros.protocol.graph.parameters_file`.
    """

    log_dir: Path
    params_file: Path | None = None
    lease: DomainLease = field(default_factory=allocate_domain_id)
    nodes: dict[str, NodeProcess] = field(default_factory=dict)
    _starts: dict[str, int] = field(default_factory=dict)
    _contexts: list[Context] = field(default_factory=list)

    @property
    def domain_id(self) -> int:
        """The ROS_DOMAIN_ID of this runner's graph."""
        return self.lease.domain_id

    @property
    def env(self) -> dict[str, str]:
        """Environment the nodes run with."""
        return graph_environment(self.domain_id)

    def start(self, name: str, *, parameters: Mapping[str, Any] | None = None,
              ros_args: list[str] | None = None, namespace: str = '') -> NodeProcess:
        """Start node ``name`` with the parameters file plus ``-p`` overrides.

        Args:
            name: a node of :data:`railvib_ros.protocol.graph.NODES`.
            parameters: overrides, values encoded as JSON (a subset of YAML).
            ros_args: further ROS arguments appended after ``--ros-args``.
            namespace: the node's namespace (``/car2``); its topics are then ``/car2/railvib/…``.
                The node is known here as ``car2/<name>`` (``nodes``, ``stop()``'s codes).

        Raises:
            KeyError: unknown node name. ValueError: node already started.
        """
        spec = graph.NODES[name]
        key = f'{namespace.strip("/")}/{name}' if namespace.strip('/') else name
        if key in self.nodes:
            raise ValueError(f'node {key} already started')
        params_file = self.params_file or graph.parameters_file()
        argv = resolve_command(spec) + ['--ros-args', '--params-file', str(params_file)]
        if namespace.strip('/'):
            argv += ['-r', f'__ns:={namespace}']
        for parameter, value in (parameters or {}).items():
            argv += ['-p', f'{parameter}:={json.dumps(value)}']
        argv += list(ros_args or ())
        self.log_dir.mkdir(parents=True, exist_ok=True)
        # a restarted node logs to new files: the first process's logs stay readable
        self._starts[key] = self._starts.get(key, 0) + 1
        stem = key.replace('/', '_') + (f'.{self._starts[key]}' if self._starts[key] > 1 else '')
        stdout_path = self.log_dir / f'{stem}.stdout'
        stderr_path = self.log_dir / f'{stem}.stderr'
        # The child inherits SIGINT/SIGTERM blocked: a stop during interpreter start-up and
        # imports stays pending until run_node unblocks it, instead of killing the process
        # with a KeyboardInterrupt traceback.
        previous_mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            with stdout_path.open('wb') as out, stderr_path.open('wb') as err:
                process = subprocess.Popen(argv, stdout=out, stderr=err,
                                           stdin=subprocess.DEVNULL, env=self.env,
                                           start_new_session=True)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous_mask)
        node = NodeProcess(spec=spec, process=process, stdout_path=stdout_path,
                           stderr_path=stderr_path, namespace=namespace,
                           parameters=dict(parameters or {}), ros_args=tuple(ros_args or ()))
        self.nodes[key] = node
        return node

    def start_run(self, nodes: Sequence[graph.LaunchedNode], *,
                  overrides: Mapping[str, Mapping[str, Any]] | None = None) -> None:
        """Start the nodes of a run (:func:`railvib_ros.protocol.graph.full_run`) as the launch
        file does; ``overrides`` by node name go on top of each node's parameters (every
        vehicle's).
        """
        for node in nodes:
            self.start(node.name, namespace=node.namespace, parameters={
                **node.parameters, **(overrides or {}).get(node.name, {})})

    def stop(self, *, timeout_s: float = STOP_TIMEOUT_S) -> dict[str, int]:
        """SIGINT every running node in reverse start order; return exit codes by name.

        A node still running ``timeout_s`` after SIGINT gets SIGTERM, then SIGKILL 2 s later
        (its exit code is then negative, the signal number).
        """
        for node in reversed(list(self.nodes.values())):
            if node.returncode is None:
                node.returncode = _interrupt(node.process, timeout_s)
        return {name: node.returncode for name, node in self.nodes.items()
                if node.returncode is not None}

    def restart(self, name: str, *, parameters: Mapping[str, Any] | None = None,
                timeout_s: float = STOP_TIMEOUT_S) -> tuple[int, NodeProcess]:
        """Stop node ``name`` (its key in :attr:`nodes`, ``car2/<name>`` in a namespace) with
        SIGINT and start it again as it was started (namespace, parameters, ROS arguments),
        ``parameters`` on top of the first start's; return (old exit code, new).

        Raises:
            KeyError: if ``name`` was not started.
        """
        old = self.nodes.pop(name)
        if old.returncode is None:
            old.returncode = _interrupt(old.process, timeout_s)
        return old.returncode, self.start(
            old.spec.name, parameters={**old.parameters, **(parameters or {})},
            ros_args=list(old.ros_args), namespace=old.namespace)

    def client_context(self) -> Context:
        """Return a new rclpy Context initialised in this runner's domain (no signal handlers).

        Sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in ``os.environ`` (process-wide) first.
        The context is shut down by :meth:`close`.
        """
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.pop('ROS_LOCALHOST_ONLY', None)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self._contexts.append(context)
        return context

    def close(self) -> None:
        """Stop the nodes, shut down client contexts, release the domain id."""
        self.stop()
        for context in self._contexts:
            context.try_shutdown()
        self._contexts.clear()
        self.lease.release()

    def __enter__(self) -> GraphRunner:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


def _interrupt(process: subprocess.Popen[bytes], timeout_s: float) -> int:
    for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 2.0),
                        (signal.SIGKILL, 2.0)):
        if process.poll() is not None:
            break
        process.send_signal(sig)
        try:
            process.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            continue
    return process.wait()


def wait_until(condition: Callable[[], object], timeout_s: float, *, poll_s: float = 0.02,
               describe: Callable[[], str] | None = None) -> None:
    """Poll ``condition()`` every ``poll_s`` (s) until it is true.

    Raises:
        TimeoutError: if it is not within ``timeout_s`` (s), with ``describe()`` if given.
    """
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            state = f': {describe()}' if describe else ''
            raise TimeoutError(f'condition not met within {timeout_s} s{state}')
        time.sleep(poll_s)


class Spinner:
    """Spin rclpy nodes of this process on a background thread until :meth:`close`.

    All nodes must belong to the same context. Use as a context manager, or call
    :meth:`close`. The nodes stay the caller's (destroyed with their context or by the caller).
    """

    def __init__(self, *nodes: Node, poll_s: float = 0.02) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self._context = nodes[0].context
        self._executor = SingleThreadedExecutor(context=self._context)
        self._nodes = list(nodes)
        for node in nodes:
            self._executor.add_node(node)
        self._poll_s = poll_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def add(self, node: Node) -> None:
        """Spin ``node`` (same context) too."""
        self._nodes.append(node)
        self._executor.add_node(node)

    def _spin(self) -> None:
        while not self._stop.is_set() and self._context.ok():
            self._executor.spin_once(timeout_sec=self._poll_s)

    def close(self) -> None:
        """Stop spinning and let go of the nodes (idempotent)."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        for node in self._nodes:
            self._executor.remove_node(node)
        self._nodes.clear()

    def __enter__(self) -> Spinner:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


def wait_for_node(name: str, *, context: Context, timeout_s: float,
                  namespace: str | None = None) -> None:
    """Block until node ``name`` (in ``namespace``, e.g. ``/car2``; None: in any) is visible
    in ``context``'s graph.

    Raises:
        TimeoutError: if it does not appear within ``timeout_s`` (s).
    """
    import rclpy

    probe = rclpy.create_node(f'railvib_probe_{os.getpid()}', context=context,
                              start_parameter_services=False)

    def visible() -> bool:
        return any(found == name and namespace in (None, found_namespace)
                   for found, found_namespace in probe.get_node_names_and_namespaces())

    try:
        wait_until(visible, timeout_s, poll_s=0.05,
                   describe=lambda: f'node {name} did not appear')
    finally:
        probe.destroy_node()


def wait_for_subscribers(publisher: Publisher, count: int, *, timeout_s: float) -> None:
    """Block until ``publisher`` (an rclpy Publisher) is matched by ``count`` subscriptions.

    Raises:
        TimeoutError: if fewer are matched after ``timeout_s`` (s).
    """
    wait_until(lambda: publisher.get_subscription_count() >= count, timeout_s,
               describe=lambda: f'{publisher.topic_name}: fewer than {count} subscribers')


def set_parameters(node_name: str, values: Mapping[str, Any], timeout_s: float, *,
                   context: Context | None = None) -> list[SetParametersResult]:
    """Set parameters of a node in another process through ``/<node_name>/set_parameters``.

    Args:
        node_name: fully qualified node name without the leading slash (``vehicle_simulator``).
        values: parameter name → Python value (bool, int, float, str or a list of one type).
        timeout_s: total time allowed for service discovery and the call (s).
        context: rclpy Context to use (e.g. :meth:`GraphRunner.client_context`); default: the
            default context, which must be initialised.

    Returns:
        One ``rcl_interfaces.msg.SetParametersResult`` per value, in order: ``successful`` and,
        when rejected, ``reason``.

    Raises:
        TimeoutError: the service did not appear or answer within ``timeout_s``.
    """
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    deadline = time.monotonic() + timeout_s
    node = rclpy.create_node(f'railvib_param_client_{os.getpid()}', context=context,
                             start_parameter_services=False)
    executor = SingleThreadedExecutor(context=node.context)
    try:
        executor.add_node(node)
        client: Any = node.create_client(SetParameters, f'/{node_name}/set_parameters')
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f'/{node_name}/set_parameters not available after {timeout_s} s')
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        future = client.call_async(request)
        executor.spin_until_future_complete(
            future, timeout_sec=max(0.0, deadline - time.monotonic()))
        if not future.done():
            raise TimeoutError(f'/{node_name}/set_parameters did not answer in {timeout_s} s')
        response = future.result()
        assert response is not None  # done without an exception
        return list(response.results)
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
