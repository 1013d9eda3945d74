"""Shared node plumbing: the ``main`` wrapper, the executor spin loop, QoS profiles, throttling.

Every console script of the package is ``def main() -> int: return run_node(MyNode)``. The
wrapper gives all nodes the same behaviour: SIGINT or SIGTERM → clean shutdown and exit code 0
without a traceback; a :class:`~railvib_ros.errors.ConfigError` (or an rclpy parameter error, a
missing or unparsable ``--params-file``) while the node is built → one line on stderr and exit
code 2; a worker thread that fails (:func:`run_until_shutdown`) → a fatal log line with the
error, the node shuts down, exit code 1.
"""
from __future__ import annotations

import contextlib
import ctypes
import enum
import faulthandler
import gc
import os
import signal
import sys
import tempfile
import threading
import time
import traceback
import weakref
from typing import Callable, Iterator, NoReturn, Protocol, runtime_checkable

import rclpy
import yaml
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from railvib_ros.config import read_yaml
from railvib_ros.errors import ConfigError, RailvibError

__all__ = ['check_params_files', 'CLOCK_QOS', 'Closeable', 'ended_by_shutdown', 'ExecutorKind',
           'EXIT_CONFIG_ERROR', 'EXIT_OK', 'EXIT_WORKER_FAILED', 'fail_node', 'LATCHED_QOS',
           'log_at_exit', 'make_executor', 'ProgressListener', 'quiet_at_shutdown',
           'RefusedPublishes', 'run_node', 'run_until_shutdown', 'SHUTDOWN_GRACE_S',
           'SPIN_TIMEOUT_S', 'spin_until_shutdown', 'stream_publisher', 'STREAM_QOS',
           'TEARDOWN_STUCK_S', 'TEARDOWN_TIMEOUT_S', 'Throttle', 'throttled_warning']

EXIT_OK = 0
EXIT_WORKER_FAILED = 1
EXIT_CONFIG_ERROR = 2

STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""QoS of every data stream of the graph (1 kHz outputs, irregularity chunks): reliable, 5000
deep (5 s at 1 kHz: rides out the 50-400 ms stalls and catch-up bursts seen on the 2-core
machine), volatile. A reliable KEEP_LAST writer never blocks the publishing loop; a
reader that falls more than ``depth`` samples behind loses the oldest ones."""

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Latched topics (graph.LATCHED_TOPICS): a late subscriber gets the last message."""

CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""QoS of ``/clock``: what rclpy's TimeSource subscribes with (best effort, depth 1)."""

SPIN_TIMEOUT_S = 0.1
"""Longest a spin call blocks (s): bounds the latency of noticing a shutdown."""

# rclpy shuts the contexts down on a thread of its own after a signal, while a call into rcl
# may already fail on the context going down: an error is the shutdown's if the context goes
# down within this time (s).
SHUTDOWN_GRACE_S = 1.0

TEARDOWN_TIMEOUT_S = 2.0
"""Longest the middleware's teardown may take after a node's ``close()`` (s). It hung in CI
and here (the simulator or the recorder after its close: ``ros2 launch`` escalated to SIGKILL
and exited 1). With a ``close()`` that takes well under 3 s (a bag's index, a thread's join), a
stop is within launch's 5 s from SIGINT to SIGTERM whatever rclpy or DDS do at the end."""

TEARDOWN_STUCK_S = 3.0
"""After this long (s) a teardown that holds the interpreter (no Python thread can run) ends
the process from C (faulthandler): every thread's stack and exit code 1, for it is a hang
(Python's unflushed stdout is lost then; the nodes log to stderr and rcutils' C streams)."""


def stream_publisher(node: Node, message_type: type, topic: str) -> Publisher:
    """A publisher of a data stream: :data:`STREAM_QOS`, with the standard overrides of
    history, depth and reliability (``-p qos_overrides./railvib/vehicle/step.publisher.depth:=
    100`` or in a params file) as rclcpp and rclpy nodes take them: read-only parameters, read
    at start-up."""
    # rclpy writes the overrides into the profile it is given: a copy, not STREAM_QOS itself
    qos = QoSProfile(history=STREAM_QOS.history, depth=STREAM_QOS.depth,
                     reliability=STREAM_QOS.reliability, durability=STREAM_QOS.durability)
    return node.create_publisher(message_type, topic, qos, qos_overriding_options=(
        QoSOverridingOptions.with_default_policies()))


class ExecutorKind(enum.Enum):
    """Which rclpy executor :func:`run_node` spins the node with."""

    EVENTS = 'events'
    SINGLE_THREADED = 'single'


@runtime_checkable
class Closeable(Protocol):
    """A node with resources to release after spinning ends (bag files, worker threads)."""

    def close(self) -> None:
        """Release resources; called once, when spinning has ended (a further SIGINT or SIGTERM
        does nothing: the Python-level handlers are no-ops). Not bounded in time; what follows
        it is (:data:`TEARDOWN_TIMEOUT_S`)."""


def make_executor(kind: ExecutorKind) -> Executor:
    """Return a new executor of ``kind`` in the default context (rclpy must be initialised)."""
    if kind is ExecutorKind.EVENTS:
        return EventsExecutor()
    return SingleThreadedExecutor()


def spin_until_shutdown(executor: Executor) -> None:
    """Spin ``executor`` until its context shuts down (SIGINT/SIGTERM or ``rclpy.shutdown``).

    Spins with ``spin_once`` and a timeout rather than ``spin()``: in rclpy 9.1.2
    ``EventsExecutor.spin()`` does not return when a signal shuts the context down (it busy
    loops at 100 % CPU), while a ``spin_once`` loop checking ``rclpy.ok()`` stops at once.
    """
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except ExternalShutdownException:
        pass
    except Exception:  # noqa: BLE001 - RCLError when a signal lands between ok() and the wait
        if not ended_by_shutdown(rclpy.get_default_context()):
            raise


def ended_by_shutdown(context: Context, *, grace_s: float = SHUTDOWN_GRACE_S) -> bool:
    """Whether an error just raised is the shutdown's: ``context`` is down, or goes down within
    ``grace_s`` (s) — the error can come before rclpy's signal thread has shut the context
    down (seen under load: a pybind11 "Unable to convert call argument" from ``spin_once``)."""
    deadline_s = time.monotonic() + grace_s
    while context.ok():
        if time.monotonic() >= deadline_s:
            return False
        time.sleep(0.01)
    return True


def run_node(
    node_factory: Callable[[], Node],
    *,
    executor_kind: ExecutorKind | Callable[[Node], ExecutorKind] = ExecutorKind.EVENTS,
    argv: list[str] | None = None,
) -> int:
    """Build a node, spin it until SIGINT/SIGTERM, clean up, and return the exit code.

    Args:
        node_factory: builds the node once rclpy is initialised (ROS arguments such as
            ``--ros-args --params-file`` are already parsed). It may raise ConfigError or an
            rclpy ParameterException for bad configuration.
        executor_kind: the executor, or a function of the built node choosing it (e.g. from a
            read-only parameter).
        argv: command line (default ``sys.argv``).

    Returns:
        2 if the node could not be built because of its configuration (one line
        ``<program>: error: <reason>`` on stderr). Otherwise it ends the process once the node
        is closed: 0 after a signal-initiated shutdown, 1 after a worker thread failed. The
        rest of the teardown is bounded (:func:`_bound_teardown`): the same code after
        :data:`TEARDOWN_TIMEOUT_S`, or 1 (as a failed worker) when it holds the GIL past
        :data:`TEARDOWN_STUCK_S`.
    """
    argv = sys.argv if argv is None else argv
    program = argv[0].rsplit('/', 1)[-1] if argv else 'railvib_ros'
    # A signal while the node is being built (bag half open) is deferred until it is built;
    # the spin loop then sees the shutdown at once and close() runs as usual. Blocked before
    # rclpy.init so that the DDS threads it starts inherit the mask: the deferred signal can
    # only be taken by the main thread, after unblocking.
    stop_signals = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, stop_signals)
    # rclpy's handler (installed by init) shuts the context down and chains to the Python
    # one: a no-op, so no signal raises KeyboardInterrupt wherever the main thread is. A Ctrl-C
    # to `ros2 launch` sends two (the terminal's, then launch's): the second once landed after
    # the spin and ended the simulator with a traceback and exit -2.
    for signum in stop_signals:
        signal.signal(signum, _stop_requested)
    try:
        _init_rclpy(argv)
        node = node_factory()
    except (RailvibError, ParameterException) as exc:
        print(f'{program}: error: {_one_line(exc)}', file=sys.stderr)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, stop_signals)
        rclpy.try_shutdown()
        return EXIT_CONFIG_ERROR
    # what start-up made (modules, rclpy, the compiled model, numba's compiler: ~85 000
    # objects) is never garbage: frozen out of the collector, whose full passes over it took
    # 20-60 ms with every thread stopped (a 1 kHz loop's wakes up to 100 ms late)
    gc.freeze()
    name = node.get_name()  # (its handle may be gone once the context is)
    kind = executor_kind(node) if callable(executor_kind) else executor_kind
    executor = make_executor(kind)
    executor.add_node(node)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, stop_signals)
    spin_until_shutdown(executor)
    # a further Ctrl-C cannot interrupt closing a bag half way; SIGKILL stays the hard stop
    if isinstance(node, Closeable):
        node.close()
    code = EXIT_WORKER_FAILED if node in _FAILED_NODES else EXIT_OK
    _bound_teardown(name, code)
    for timer in node.timers:  # nothing fires while the executor shuts down
        timer.cancel()
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    _exit_now(code)


def _bound_teardown(name: str, code: int) -> None:
    """End the process with ``code`` if what is left after ``close()`` (the middleware's
    goodbyes: executor, node, context) takes over :data:`TEARDOWN_TIMEOUT_S`: a warning, the
    threads' stacks for whoever debugs it, and the exit. Everything the node promised (its bag
    closed, its final status logged) is done by then. A teardown stuck with the GIL held
    (no Python thread runs) is ended from C at :data:`TEARDOWN_STUCK_S`, exit code 1."""
    faulthandler.dump_traceback_later(TEARDOWN_STUCK_S, exit=True)

    def expire() -> None:
        # (the C backstop stays armed: a flush below can block on a stream's lock too)
        print(f'[WARN] [{name}]: the middleware\'s teardown took over {TEARDOWN_TIMEOUT_S} s: '
              'exiting without it; where each thread was:', file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        _exit_now(code)

    watchdog = threading.Timer(TEARDOWN_TIMEOUT_S, expire)
    watchdog.daemon = True
    watchdog.start()


def _stop_requested(signum: int, frame: object) -> None:
    """Python-level handler of SIGINT and SIGTERM: nothing to do, rclpy's has shut down."""


# libc's fflush, looked up at import: at exit a dlopen would wait for the loader's lock, which
# a thread of the middleware may hold while it ends
_FLUSH_C_STREAMS = ctypes.CDLL(None).fflush


def _exit_now(code: int) -> NoReturn:
    """End the process with ``code`` once everything is closed and logged, without running
    the executor's destructor: rclpy 9.1.2's EventsExecutor aborts the process in it now and
    then (SIGABRT, ~1 SIGTERM'd simulator in 40 here, wherever it runs: at ``del`` or at
    interpreter exit), which turned a clean stop into exit code -6."""
    sys.stdout.flush()
    sys.stderr.flush()
    _FLUSH_C_STREAMS(None)  # the C streams rcutils logs to
    os._exit(code)


def _init_rclpy(argv: list[str]) -> None:
    """``rclpy.init``: rcl is the judge of a params file (it reads the ``!!python/tuple`` lists
    launch_ros writes); when it refuses one, :func:`check_params_files` names the file and the
    line where it can, else rcl's own reason is the message.

    Raises:
        ConfigError: arguments rcl cannot use (one line).
    """
    with _stderr_held() as held:
        try:
            rclpy.init(args=argv)
        except RuntimeError as exc:  # rcl's RCLError
            reason = _one_line(exc).split(', at ')[0].removeprefix('failed to initialize rcl: ')
        else:
            held.release()
            return
    check_params_files(argv)
    raise ConfigError(reason)


class _HeldStderr:
    released = False

    def release(self) -> None:
        """Let what was held through (the call succeeded: its lines are not noise)."""
        self.released = True


@contextlib.contextmanager
def _stderr_held() -> Iterator[_HeldStderr]:
    # rcl logs "Failed to parse global arguments" beside the error it raises: a refused
    # argument is to be one line, so what rcl writes is dropped unless the call succeeds
    sys.stderr.flush()
    saved_fd = os.dup(2)
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        held = _HeldStderr()
        try:
            yield held
        finally:
            os.dup2(saved_fd, 2)
            os.close(saved_fd)
            if held.released:
                capture.seek(0)
                sys.stderr.buffer.write(capture.read())
                sys.stderr.flush()


class _ParamsFileLoader(yaml.SafeLoader):
    """YAML as rcl reads a params file: safe, and the ``!!python/tuple`` of launch_ros a list."""


_ParamsFileLoader.add_constructor(
    'tag:yaml.org,2002:python/tuple',
    lambda loader, node: loader.construct_sequence(node))  # type: ignore[arg-type]


def check_params_files(argv: list[str]) -> None:
    """Explain a ``--params-file`` rcl refused: missing, not YAML (with the line), or not a
    mapping of node names to mappings.

    Raises:
        ConfigError: naming the file and what is wrong with it.
    """
    for flag, path in zip(argv, argv[1:]):
        if flag != '--params-file':
            continue
        document = read_yaml(path, source=f'--params-file {path}', loader=_ParamsFileLoader)
        if not isinstance(document, dict) or not all(
                isinstance(section, dict) for section in document.values()):
            raise ConfigError(f'--params-file {path}: expected a mapping of node names to '
                              '"ros__parameters:" mappings')


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__


class Throttle:
    """Rate limiter for log lines in 1 kHz paths: at most one line per ``period_s`` per key.

    Lines suppressed in between are counted and reported with the next line that passes.
    """

    def __init__(self, *, logger: RcutilsLogger, period_s: float = 1.0) -> None:
        """Wrap ``logger``; ``period_s`` is the minimum wall-time gap (s) between lines of a key.

        Raises:
            ValueError: if ``period_s`` is not positive.
        """
        if not period_s > 0.0:
            raise ValueError(f'period_s must be > 0, got {period_s}')
        self._logger = logger
        self._period_s = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warning(self, key: str, message: str, *, period_s: float | None = None) -> bool:
        """Log ``message`` as a warning unless ``key`` logged less than ``period_s`` (default:
        the throttle's) ago.

        Returns:
            True if the line was logged, False if it was suppressed (and counted).
        """
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < (period_s or self._period_s):
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        self._last[key] = now
        suppressed = self._suppressed.pop(key, 0)
        suffix = f' ({suppressed} similar suppressed)' if suppressed else ''
        self._logger.warning(message + suffix)
        return True


_THROTTLES: weakref.WeakKeyDictionary[Node, Throttle] = weakref.WeakKeyDictionary()


def throttled_warning(node: Node, message: str, *, period_s: float = 1.0) -> bool:
    """Log ``message`` on ``node``'s logger at most once per ``period_s`` (s) per call site.

    Returns:
        True if logged, False if suppressed (counted and reported with the next line).
    """
    throttle = _THROTTLES.get(node)
    if throttle is None:
        throttle = _THROTTLES[node] = Throttle(logger=node.get_logger(), period_s=period_s)
    caller = sys._getframe(1)
    return throttle.warning(f'{caller.f_code.co_filename}:{caller.f_lineno}', message)


class RefusedPublishes:
    """Publishes the middleware refused while the node runs: counted and warned about, and the
    node goes on (the consumers' gap handling flags what they miss).

    Seen under load after a reader was killed with -9: a reliable writer whose history holds
    samples the dead reader never acknowledged blocks up to Fast DDS's max_blocking_time and
    then fails (``RCLError: cannot publish data``), until the reader's lease ends. A refusal
    once the shutdown began is the shutdown's: raised again.
    """

    def __init__(self, node: Node) -> None:
        self.count = 0
        self._node = node

    def add(self, error: RuntimeError, what: str) -> None:
        """Count ``error`` of publishing ``what``, or raise it when the node shuts down."""
        if not self._node.context.ok():
            raise error
        self.count += 1
        throttled_warning(self._node, f'the middleware refused to publish {what} ({self.count} '
                          f'so far; a reader killed without a goodbye?): {_one_line(error)}')


_FAILED_NODES: weakref.WeakSet[Node] = weakref.WeakSet()


def run_until_shutdown(node: Node, body: Callable[[], None]) -> None:
    """Run a node's worker-thread ``body``; an error raised because SIGINT/SIGTERM shut the
    context down meanwhile (publish or graph query on a dead context) ends it quietly.

    Any other error is fatal: a node whose worker died must not stay up looking alive. It is
    logged (fatal, with the traceback on stderr), the context is shut down, and
    :func:`run_node` returns 1.
    """
    try:
        body()
    except Exception as exc:  # noqa: BLE001 - rclpy raises RCLError (not exported) when dead
        if ended_by_shutdown(node.context):
            return
        _FAILED_NODES.add(node)
        traceback.print_exc()
        node.get_logger().fatal(f'worker thread failed, shutting down: {_one_line(exc)}')
        node.context.try_shutdown()


def fail_node(node: Node, message: str) -> None:
    """End ``node`` for a fault it cannot work on with (exit 1 from :func:`run_node`, after its
    ``close()``): one fatal line, no traceback."""
    if node in _FAILED_NODES or not node.context.ok():
        return
    _FAILED_NODES.add(node)
    node.get_logger().fatal(message)
    node.context.try_shutdown()


def quiet_at_shutdown(node: Node, callback: Callable[[], None]) -> Callable[[], None]:
    """``callback`` for a timer that publishes or queries the graph: a SIGINT or SIGTERM may
    shut the context down while the executor runs it, and the error that raises then is the
    shutdown, not a failure (rclpy would log it as a fatal exception in the callback)."""
    def run() -> None:
        try:
            callback()
        except Exception:  # noqa: BLE001 - rclpy's RCLError when dead
            if not ended_by_shutdown(node.context):
                raise

    return run


def log_at_exit(node: Node, message: str) -> None:
    """Log from ``close()``: to rosout while the context lives, else straight to stderr."""
    if node.context.ok():
        node.get_logger().info(message)
        return
    try:
        name = node.get_name()
    except Exception:  # noqa: BLE001 - rclpy's InvalidHandle: shut down from a callback
        name = type(node).__name__
    print(f'[INFO] [{name}]: {message}', file=sys.stderr)


class ProgressListener:
    """The consumers' progress reports (railvib_ros.protocol.flow) a node paces itself to: the book
    of the latest reports and an event set when one arrives (to wake a waiting worker thread)."""

    def __init__(self, node: Node) -> None:
        from std_msgs.msg import String

        from railvib_ros.protocol import graph
        from railvib_ros.protocol.flow import ProgressBook

        self.book = ProgressBook()
        self.moved = threading.Event()
        node.create_subscription(String, graph.PROGRESS_TOPIC, self._on_report, 10)

    def _on_report(self, message) -> None:
        if self.book.add(message.data, time.monotonic()):
            self.moved.set()

    def wait(self, timeout_s: float) -> None:
        """Sleep until the next report, at most ``timeout_s``."""
        self.moved.wait(timeout_s)
        self.moved.clear()
