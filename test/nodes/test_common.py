"""The node wrapper (railvib_ros.nodes.common.run_node): what every node does on failure."""
from __future__ import annotations

import subprocess
import sys

from railvib_ros.graph_runner import allocate_domain_id, graph_environment

BROKEN_WORKER = '''
import threading
from rclpy.node import Node
from railvib_ros.nodes.common import run_node, run_until_shutdown


class Broken(Node):
    def __init__(self):
        super().__init__('broken_worker')
        threading.Thread(target=run_until_shutdown, args=(self, self._work), daemon=True).start()

    def _work(self):
        raise ZeroDivisionError('the step went wrong')


raise SystemExit(run_node(Broken))
'''


def test_a_failed_worker_thread_stops_the_node_with_exit_1():
    # a node whose stepping thread died must not stay up looking alive
    lease = allocate_domain_id()
    try:
        done = subprocess.run([sys.executable, '-c', BROKEN_WORKER], capture_output=True,
                              text=True, timeout=60, env=graph_environment(lease.domain_id))
    finally:
        lease.release()
    assert done.returncode == 1, done.stderr
    assert 'worker thread failed, shutting down: the step went wrong' in done.stderr
    assert 'ZeroDivisionError' in done.stderr  # the traceback, for whoever debugs it
