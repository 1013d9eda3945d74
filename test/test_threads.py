"""A whole run takes one BLAS thread for itself and gives the caller's setting back
(railvib_ros.threads): no process-wide effect of calling the core."""
from __future__ import annotations

import numpy as np
import pytest

from railvib_ros.model.presets import load_vehicle_config
from railvib_ros.model.simulator import VehicleSimulator

threadpoolctl = pytest.importorskip('threadpoolctl', reason='threadpoolctl is optional')


def _blas_threads() -> set[int]:
    return {pool['num_threads'] for pool in threadpoolctl.threadpool_info()
            if pool['user_api'] == 'blas'}


def test_a_whole_run_takes_one_blas_thread_and_gives_the_callers_back(monkeypatch):
    config = load_vehicle_config()
    simulator = VehicleSimulator(params=config.preset(), settings=config.settings())
    simulator.start_on_rail(np.zeros(8))
    inner = VehicleSimulator._run
    during: list[set[int]] = []

    def watched(self, *args, **kwargs):
        during.append(_blas_threads())
        return inner(self, *args, **kwargs)

    monkeypatch.setattr(VehicleSimulator, '_run', watched)
    with threadpoolctl.threadpool_limits(limits=2, user_api='blas'):
        assert _blas_threads() == {2}
        result = simulator.run(np.zeros((100, 8)))
        assert _blas_threads() == {2}   # the caller's again
    assert during[0] == {1} and len(result.time_s) == 100
