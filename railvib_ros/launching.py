"""What ``ros2 launch`` of the package needs in the launch process beyond launch itself.

On Python < 3.13 asyncio's subprocess transports signal a child through
``subprocess.Popen.send_signal``, which polls the child first (``waitpid``). A node that exited
between launch deciding to stop it and the signal (Ctrl-C reaches every node at once) is then
reaped there, behind asyncio's child watcher, which reports exit code 255 ("Unknown child
process pid ..., will report returncode 255"): launch logs "process has died [exit code 255]"
and the run ends with exit 1. Seen here in 2 of ~70 Ctrl-C'd runs under load. That is CPython's
gh-87744, fixed in 3.13 by sending the signal with ``os.kill`` alone (python/cpython#121126);
:func:`signal_children_without_reaping` gives the launch process that behaviour, and keeps
Popen's check that a child whose exit is known is not signalled (a reaped pid can be reused:
gh-127049 is the gap that remains, between the watcher's reap and the loop's callback).
"""
from __future__ import annotations

import os
import signal
import sys
from asyncio.base_subprocess import BaseSubprocessTransport

__all__ = ['signal_children_without_reaping']


def signal_children_without_reaping() -> None:
    """Make asyncio's subprocess transports send ``send_signal``, ``terminate`` and ``kill``
    with ``os.kill`` alone, as CPython 3.13 does on POSIX: the child watcher stays the only
    reaper. Idempotent; nothing to do on Python 3.13+ or Windows."""
    if sys.version_info >= (3, 13) or sys.platform == 'win32':
        return
    for name, method in (('send_signal', _send_signal), ('terminate', _terminate),
                         ('kill', _kill)):
        setattr(BaseSubprocessTransport, name, method)


def _send_signal(self: BaseSubprocessTransport, signum: int) -> None:
    process = self._proc
    if process is None:  # the transport is closed (asyncio's own check)
        raise ProcessLookupError()
    if process.returncode is not None:  # reaped and known: its pid may be another's now
        return
    try:
        os.kill(process.pid, signum)
    except ProcessLookupError:  # reaped meanwhile: nothing left to stop
        pass


def _terminate(self: BaseSubprocessTransport) -> None:
    _send_signal(self, signal.SIGTERM)


def _kill(self: BaseSubprocessTransport) -> None:
    _send_signal(self, signal.SIGKILL)
