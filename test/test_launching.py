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


@pytest.fixture
def patched(monkeypatch):
    """The fix applied, and asyncio's own methods back after the test."""
    for name in ('send_signal', 'terminate', 'kill'):
        monkeypatch.setattr(BaseSubprocessTransport, name, getattr(BaseSubprocessTransport, name))
    signal_children_without_reaping()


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
def test_a_child_that_has_exited_is_signalled_and_left_to_the_child_watcher(patched, stop):
    child = _exited_child()
    stop(_transport_of(child))
    # still there for asyncio's watcher to reap with its exit code (Popen's poll took it on
    # Python 3.11, and the watcher reported 255)
    pid, status = os.waitpid(child.pid, os.WNOHANG)
    assert pid == child.pid and os.waitstatus_to_exitcode(status) == 0


def test_a_child_reaped_meanwhile_is_nothing_to_stop(patched, monkeypatch):
    child = subprocess.Popen(['true'])
    os.waitid(os.P_PID, child.pid, os.WEXITED | os.WNOWAIT)
    transport = _transport_of(child)
    os.waitpid(child.pid, 0)  # reaped behind Popen's back (the watcher): the pid is free
    monkeypatch.setattr(os, 'kill', _no_such_process)
    transport.send_signal(signal.SIGINT)


def test_a_child_whose_exit_is_known_is_not_signalled(patched, monkeypatch):
    # its pid may be another process's by now
    child = subprocess.Popen(['true'])
    child.wait()
    monkeypatch.setattr(os, 'kill', _signalled_someone)
    _transport_of(child).send_signal(signal.SIGINT)


def _no_such_process(pid: int, signum: int) -> None:
    raise ProcessLookupError(pid)


def _signalled_someone(pid: int, signum: int) -> None:
    raise AssertionError(f'signal {signum} sent to pid {pid}')


def test_the_launch_file_applies_it(monkeypatch):
    pytest.importorskip('launch_ros', reason='launch_ros is not installed')
    spec = importlib.util.spec_from_file_location('railvib_launch', LAUNCH_FILE)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    asyncio_own = _unpatched_send_signal
    monkeypatch.setattr(BaseSubprocessTransport, 'send_signal', asyncio_own)
    monkeypatch.setattr(BaseSubprocessTransport, 'terminate', BaseSubprocessTransport.terminate)
    monkeypatch.setattr(BaseSubprocessTransport, 'kill', BaseSubprocessTransport.kill)
    module.generate_launch_description()
    replaced = BaseSubprocessTransport.send_signal is not asyncio_own
    assert replaced == (sys.version_info < (3, 13) and sys.platform != 'win32')


def _unpatched_send_signal(self, signum: int) -> None:
    """A stand-in for asyncio's own method (3.13+ keeps it)."""
