"""For a full ROS 2 install: the rig, and optionally the example PD pitch controller.

Run as ``ros2 launch blade_rig_sim rig.launch.py [params_file:=...] [controller:=true]
[kd:=0.0025] [start_time_s:=0.0]``.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    """The rig node on ``params_file``; the PD controller when ``controller`` is true."""
    default_params = PathJoinSubstitution([FindPackageShare("blade_rig_sim"), "config", "rig.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params),
        DeclareLaunchArgument("controller", default_value="false"),
        DeclareLaunchArgument("kd", default_value="0.0025"),
        DeclareLaunchArgument("start_time_s", default_value="0.0"),
        Node(package="blade_rig_sim", executable="rig_node", name="rig_node", output="screen",
             parameters=[LaunchConfiguration("params_file")]),
        Node(package="blade_rig_sim", executable="pitch_controller", name="pitch_controller",
             output="screen", condition=IfCondition(LaunchConfiguration("controller")),
             parameters=[{
                 "kd": ParameterValue(LaunchConfiguration("kd"), value_type=float),
                 "start_time_s": ParameterValue(LaunchConfiguration("start_time_s"),
                                                value_type=float),
             }]),
    ])
