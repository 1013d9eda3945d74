"""A launch test in the ROS 2 convention (launch_testing): the package's own launch file,
installed, runs the graph; the test listens on the step topic while it runs and checks the exit
codes and the bag after shutdown.

It runs where a ROS user's tools run it, on an installed package (``colcon build``, then ``.
install/setup.sh``): ``colcon test --packages-select railvib_ros``, or ``launch_test
test/test_railvib_launch.py``, or pytest with launch_testing's plugin (pytest < 8.1, e.g. a ROS
2 Kilted install's 7.4.4). Elsewhere it is skipped: under the pinned pytest without
launch_testing (``test/test_ros2_tools.py`` runs it here, in ``.venv-launch-testing``).
"""
from __future__ import annotations

import os
import tempfile
import time
import unittest
from pathlib import Path

import numpy as np
import pytest

launch_testing = pytest.importorskip(
    'launch_testing', reason='launch_testing is not installed (its pytest plugin needs '
    'pytest < 8.1: run it with launch_test or in .venv-launch-testing)')
# not an installed package: nothing to launch. A mark, not a module-level skip: launch_testing's
# plugin imports every test module in its collection hook, where a skip ends the collection of
# the whole directory
INSTALLED = 'AMENT_PREFIX_PATH' in os.environ

import launch  # noqa: E402 - only where launch_testing is
import launch_testing.actions  # noqa: E402
import launch_testing.asserts  # noqa: E402
from ament_index_python.packages import get_package_share_directory  # noqa: E402
from launch.launch_description_sources import PythonLaunchDescriptionSource  # noqa: E402

from railvib_ros.protocol import graph  # noqa: E402
from railvib_ros.analysis.bag import read_step_records  # noqa: E402
from railvib_ros.model.presets import load_vehicle_config  # noqa: E402

STEPS = 2000  # 2 s of the 1 kHz stream
BAG = Path(tempfile.mkdtemp(prefix='railvib_launch_test_')) / 'bag'


@pytest.mark.launch_test
@pytest.mark.skipif(not INSTALLED, reason='the package is not installed (colcon build; . '
                    'install/setup.sh)')
def generate_test_description():
    """The installed launch file with its defaults, the bag in a scratch directory."""
    launch_file = Path(get_package_share_directory(graph.PACKAGE_NAME)) / 'launch' / \
        'railvib.launch.py'
    return launch.LaunchDescription([
        launch.actions.IncludeLaunchDescription(
            PythonLaunchDescriptionSource(str(launch_file)),
            launch_arguments={'bag_path': str(BAG)}.items()),
        launch_testing.actions.ReadyToTest(),
    ])


class TestTheGraphStreams(unittest.TestCase):
    """While the graph runs: the step records come, in order, from step 1."""

    def test_steps_arrive_in_order(self):
        import rclpy
        from std_msgs.msg import Float64MultiArray

        from railvib_ros.nodes.common import STREAM_QOS
        from railvib_ros.protocol.step_record import decode_records

        rclpy.init()
        try:
            node = rclpy.create_node('railvib_launch_test_listener')
            rows: list[list[float]] = []
            node.create_subscription(Float64MultiArray, graph.STEP_TOPIC,
                                     lambda message: rows.append(list(message.data)),
                                     STREAM_QOS)
            deadline = time.monotonic() + 120.0
            while len(rows) < STEPS and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
            node.destroy_node()
        finally:
            rclpy.shutdown()
        self.assertGreaterEqual(len(rows), STEPS)
        records = decode_records(np.array(rows))
        # a late subscriber may miss the first steps; what it gets is gapless and in order
        np.testing.assert_array_equal(np.diff(records.step_index), 1)
        np.testing.assert_allclose(records.time_s, records.step_index * 1e-3, rtol=1e-9)


@launch_testing.post_shutdown_test()
class TestAfterShutdown(unittest.TestCase):
    """After the launch ends: every node exited cleanly and the bag holds the run from step 1.
    """

    def test_every_node_exited_cleanly(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info)

    def test_the_bag_holds_the_run(self):
        records = read_step_records(BAG)
        self.assertGreaterEqual(len(records.step_index), STEPS)
        np.testing.assert_array_equal(records.step_index,
                                      np.arange(1, len(records.step_index) + 1))
        # the wheels carry the vehicle: over the run the eight contact forces sum to its
        # weight, 8·P0 with the static wheel load P0 of the paper's eq. 16, (Mc/8 + Mt/4 +
        # Mw/2 + Mhub)·g (the bodies' mean acceleration over seconds is a fraction of a %);
        # each wheel's mean within the few % its dynamic load swings by on this track
        params = load_vehicle_config().preset()
        static_load_n = (params.car_mass_kg / 8 + params.bogie_mass_kg / 4
                         + params.wheelset_mass_kg / 2 + params.hub_mass_kg
                         ) * params.gravity_m_per_s2
        forces = records.contact_force_n
        self.assertAlmostEqual(forces.mean() / static_load_n, 1.0, delta=0.005)
        np.testing.assert_allclose(forces.mean(axis=0), static_load_n, rtol=0.03)
