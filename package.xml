<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>phri_controller</name>
  <version>0.1.0</version>
  <description>
    Passivity-based hybrid force/velocity/attitude controller for safe physical
    human-robot interaction (Ding, Baghbahari, Behal), with a PyBullet Baxter
    simulator bridge, MCAP recording, replay and reports.
  </description>
  <maintainer email="dev@phri-controller.invalid">phri_controller developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- the sim publishes /tf, /tf_static where tf2_msgs is installed (not in the PyPI wheels) -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>coal</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- nothing imports scipy: numba's np.linalg (svd, solve) calls LAPACK through it -->
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- brings the mcap library (and zstandard, lz4) with it -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- no rosdep key: pip install -r requirements.txt brings these (example-robot-data is also
       found as the ROS package ros-jazzy-example-robot-data, through the ament index);
       ray only for phri sweep's optional Ray runner; foxglove-sdk (PyPI) only for
       the optional live view of phri demo (its foxglove flag) -->
  <!-- example-robot-data, zstandard, ray, foxglove-sdk -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-mypy</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
