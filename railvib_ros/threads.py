"""One BLAS thread for the processes that run the model (the nodes and the offline commands).

The model's matrices are 25x25 to 75x75: multi-threaded BLAS only adds thread hand-off (a
25x75 Cholesky solve took 15 ms with OpenBLAS threads, 0.05 ms without; a 10 s whole run 4.8x
slower) and steals the second core from the ROS processes. :func:`limit_blas_threads` sets the
thread variables for BLAS libraries not loaded yet and, where threadpoolctl is installed (it is
optional: it has no rosdep key), limits the ones already loaded. It is called by
``railvib_ros.nodes`` and ``railvib_ros.cli`` when they are imported — the packages of the
executables — so that importing the core (``railvib_ros.model`` in a user's program,
``railvib_ros.protocol.graph`` in a launch file) changes nothing process-wide. The core's whole
runs (``VehicleSimulator.run``, ``run_batch``) take one thread themselves for their duration
(:func:`one_blas_thread`) and give the caller's setting back.
"""
from __future__ import annotations

import contextlib
import os
import sys
import threading
from typing import Any, Iterator

__all__ = ['limit_blas_threads', 'one_blas_thread']

_VARIABLES = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')


def limit_blas_threads() -> None:
    """Use one BLAS thread from now on, unless the environment says otherwise."""
    for variable in _VARIABLES:
        os.environ.setdefault(variable, '1')
    try:
        import threadpoolctl
    except ImportError:
        return
    threadpoolctl.threadpool_limits(limits=1, user_api='blas')


_controllers: dict[bool, Any] = {}
_controllers_lock = threading.Lock()


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """One BLAS thread inside the block (or the decorated function), the caller's setting
    after it; nothing without threadpoolctl."""
    try:
        import threadpoolctl
    except ImportError:
        yield
        return
    # the loaded BLAS libraries are inspected once (~1 ms; a limit is then ~20 µs): numpy's,
    # and again once scipy's is loaded too
    key = 'scipy.linalg' in sys.modules
    with _controllers_lock:
        controller = _controllers.get(key)
        if controller is None:
            controller = _controllers[key] = threadpoolctl.ThreadpoolController()
    with controller.limit(limits=1, user_api='blas'):
        yield
