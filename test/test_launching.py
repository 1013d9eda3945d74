"""The launch process's side (railvib_ros.launching): a child is signalled, never reaped, by
asyncio's transport (CPython gh-87744)."""
from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
from asyncio.base_subprocess import BaseSubprocessTransport
from pathlib import Path

import pytest

from railvib_ros.launching import signal_children_without_reaping

LAUNCH_FILE = Path(__file__).resolve().parents[1] / 'launch' / 'railvib.launch.py'


def _exited_child() -> subprocess.Popen:
    """A child that has exited and is not reaped yet (a zombie): a node that ended on the
    terminal's Ctrl-C just before launch signals it."""
    child = subprocess.Popen(['true'])
    os.waitid(os.P_PID, child.pid, os.WEXITED | os.WNOWAIT)
    return child


def _transport_of(child: subprocess.Popen) -> BaseSubprocessTransport:
    transport = object.__new__(BaseSubprocessTransport)  # the part send_signal uses
    transport._proc = child  # type: ignore[attr-defined]
    transport._closed = True  # type: ignore[attr-defined]  # (its __del__: nothing to close)
    return transport


@pytest.mark.skipif(sys.platform == 'win32', reason='POSIX child watchers')
@pytest.mark.parametrize('stop', [
    lambda transport: transport.send_signal(signal.SIGINT),
    lambda transport: transport.terminate(),
    lambda transport: transport.kill(),
], ids=['send_signal', 'terminate', 'kill'])
def test_a_child_that_has_exited_is_signalled_and_left_to_the_child_watcher(stop):
    signal_children_without_reaping()
    child = _exited_child()
    stop(_transport_of(child))
    # still there for asyncio's watcher to reap with its exit code (Popen's poll took it on
    # Python 3.11, and the watcher reported 255)
    pid, status = os.waitpid(child.pid, os.WNOHANG)
    assert pid == child.pid and os.waitstatus_to_exitcode(status) == 0


def test_a_child_reaped_meanwhile_is_nothing_to_stop():
    signal_children_without_reaping()
    child = subprocess.Popen(['true'])
    child.wait()
    transport = _transport_of(child)
    with pytest.MonkeyPatch.context() as patch:  # its pid is gone: the kill finds nobody
        patch.setattr(os, 'kill', _no_such_process)
        transport.send_signal(signal.SIGINT)


def _no_such_process(pid: int, signum: int) -> None:
    raise ProcessLookupError(pid)


def test_the_launch_file_applies_it():
    pytest.importorskip('launch_ros', reason='launch_ros is not installed')
    spec = importlib.util.spec_from_file_location('railvib_launch', LAUNCH_FILE)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(BaseSubprocessTransport, 'send_signal', None)
        module.generate_launch_description()
        assert BaseSubprocessTransport.send_signal is not None
        if sys.version_info < (3, 13):
            assert BaseSubprocessTransport.send_signal.__module__ == 'railvib_ros.launching'
