<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hip_reflex</name>
  <version>0.1.0</version>
  <description>
    Push-recovery reflex for a standing point-foot biped using only hip torque:
    disturbance classification (Table 1), bang-bang-bang hip-torque primitives
    (STB, ATB, UTB), a saturated LQR fallback, and a PyBullet SEA biped bridge.
  </description>
  <maintainer email="maintainers@hip-reflex.invalid">hip_reflex maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosdep keys as in ros/rosdistro rosdep/python.yaml (checked at 8468e88, 2026-08):
       pybullet and rosbags exist only as pip keys.
       pybullet: the simulator; matplotlib and rosbags: the demo's plots and bags.  The
       reflex executables import none of them (test_nodes_standalone runs reflex_node
       with them shadowed); they are exec_depends because sim_bridge and push_demo,
       which this one package also installs, need them. -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- The sweep executable: Dask (dask, distributed) has no rosdep key (checked in
       ros/rosdistro rosdep/python.yaml): pip install it (requirements.txt). -->
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
