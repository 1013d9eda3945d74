<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>railvib_ros</name>
  <version>0.1.0</version>
  <description>
    Vertical wheel-rail coupling vibration of a railway vehicle on elastic (resilient) wheels:
    a 25-DOF model stepped at 1 kHz, a track irregularity generator, bag recording and analysis.
  </description>
  <maintainer email="railvib@example.com">railvib_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- every module the package imports (test/test_package_xml.py checks it); threadpoolctl
       is optional (no rosdep key): without it the executables limit BLAS threads through the
       environment only; so is finufft (long rail profiles by a non-uniform FFT, else the
       phasor table) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <!-- mcap and mcap-ros2-support (no rosdep keys) are optional: the tests using them skip -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-pandas</test_depend>
  <test_depend>python3-mypy</test_depend>
  <test_depend>launch_testing</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
