"""The type gate: mypy on the package, configured in setup.cfg (as ros2/demos' test_mypy)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

mypy_api = pytest.importorskip('mypy.api', reason='mypy is not installed')

ROOT = Path(__file__).resolve().parents[1]
# mypy's incremental cache, per user as pip's: numpy's and scipy's stubs are checked once (~90 s
# here), a checkout's own modules again whenever their contents change (~1 s otherwise)
CACHE_DIR = Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache')) / 'railvib_ros' / 'mypy'


@pytest.mark.timeout(600)  # a cold cache on a loaded host
def test_the_package_type_checks():
    stdout, stderr, status = mypy_api.run([
        '--config-file', str(ROOT / 'setup.cfg'), '--cache-dir', str(CACHE_DIR),
        str(ROOT / 'railvib_ros')])
    assert status == 0, stdout + stderr
