"""Start the demo's three nodes with config/params.yaml (for a ROS 2 install with launch_ros).

    ros2 launch oeg_ros demo.launch.py
    ros2 launch oeg_ros demo.launch.py strategy:=mce record:=/tmp/run.mcap

The explainer and the mock human start first; the executor waits until two
nodes listen on /plan_step (min_subscribers), so no step is missed. Model
files default to the shipped demo scenario (config/demo_*.pddl); override
them in a copy of params.yaml. ``record:=FILE.mcap`` adds the recorder node,
which writes every oeg topic to FILE (play it back with ``oeg replay``).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

PACKAGE = "oeg_ros"


def generate_launch_description() -> LaunchDescription:
    params = os.path.join(get_package_share_directory(PACKAGE), "config", "params.yaml")
    strategy = LaunchConfiguration("strategy")
    record = LaunchConfiguration("record")
    return LaunchDescription([
        DeclareLaunchArgument("strategy", default_value="oeg",
                              description="oeg, oeg-minimal, mce, mme or none"),
        DeclareLaunchArgument("record", default_value="",
                              description="write every oeg topic to this MCAP file (empty: no recording)"),
        Node(package=PACKAGE, executable="explainer", name="explainer", output="screen",
             parameters=[params, {"strategy": strategy}]),
        Node(package=PACKAGE, executable="mock_human", name="mock_human", output="screen",
             parameters=[params, {"transcript": True}]),
        Node(package=PACKAGE, executable="recorder", name="recorder", output="screen",
             parameters=[params, {"file": record}],
             condition=IfCondition(PythonExpression(["'", record, "' != ''"]))),
        Node(package=PACKAGE, executable="rover_executor", name="rover_executor", output="screen",
             # The executor starts once every other node listens on /plan_step.
             parameters=[params, {"min_subscribers": PythonExpression(["3 if '", record, "' else 2"])}]),
    ])
