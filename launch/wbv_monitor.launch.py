# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Launch the wbv_ros monitoring graph in one namespace (default /wbv).

``ros2 launch wbv_ros wbv_monitor.launch.py [namespace:=/rig2] [use_sim_time:=true]
[rig:=true] [dashboard_port:=8766] [<node>_params_file:=my.yaml]`` starts the
transmissibility, prediction, comfort and diagnosis nodes and the dashboard (and the
simulated rig with ``rig:=true``). Every node's topics are relative to ``namespace``, so a
second graph needs only another namespace (and another dashboard port); ``/diagnostics``
stays absolute.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

# (launch name prefix, executable, node name, parameter file in config/, on by default)
NODES = (
    ('transmissibility', 'transmissibility_node', 'wbv_transmissibility',
     'transmissibility.yaml', None),
    ('prediction', 'prediction_node', 'wbv_prediction', 'prediction.yaml', 'predict'),
    ('comfort', 'comfort_node', 'wbv_comfort', 'comfort.yaml', None),
    ('diagnosis', 'diagnosis_node', 'wbv_diagnosis', 'diagnosis.yaml', 'diagnose'),
    ('dashboard', 'dashboard_node', 'wbv_dashboard', 'dashboard.yaml', 'dashboard'),
    ('rig', 'simulated_rig_node', 'wbv_simulated_rig', 'simulated_rig.yaml', 'rig'),
)
SWITCHES = (
    ('predict', 'true', 'start the prediction node'),
    ('diagnose', 'true', 'start the diagnosis node'),
    ('dashboard', 'true', 'start the dashboard (http://127.0.0.1:<dashboard_port>/)'),
    ('rig', 'false', 'also start the simulated rig (instead of real IMU drivers)'),
)


def generate_launch_description():
    """
    Every wbv_ros node in ``namespace``; switches and parameter files as arguments.

    One ``model`` argument (default 'rig', the simulated rig's seated chain) goes to the rig
    and to the prediction node, so that with the defaults the prediction is the rig's own
    body on every axis; give a catalog name or model file for a real subject.
    """
    share = get_package_share_directory('wbv_ros')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')
    actions = [
        DeclareLaunchArgument('namespace', default_value='/wbv',
                              description='namespace of every node and topic (/diagnostics '
                                          'stays absolute)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock (wbv-ros play publishes it)'),
        DeclareLaunchArgument('dashboard_port', default_value='8765',
                              description='dashboard TCP port (one per graph on a machine)'),
        DeclareLaunchArgument('model', default_value='rig',
                              description="body model of the rig and the prediction: 'rig' "
                                          '(seated chain), a catalog name or a model file'),
    ]
    actions += [DeclareLaunchArgument(name, default_value=default, description=text)
                for name, default, text in SWITCHES]
    for prefix, executable, name, params_file, switch in NODES:
        arg = f'{prefix}_params_file'
        actions.append(DeclareLaunchArgument(
            arg, default_value=os.path.join(share, 'config', params_file),
            description=f'{name} parameters'))
        parameters = [LaunchConfiguration(arg), {'use_sim_time': use_sim_time}]
        if executable == 'dashboard_node':
            parameters.append({'port': LaunchConfiguration('dashboard_port')})
        if executable in ('prediction_node', 'simulated_rig_node'):  # the same body
            parameters.append({'model': LaunchConfiguration('model')})
        actions.append(Node(
            package='wbv_ros', executable=executable, name=name, namespace=namespace,
            parameters=parameters, output='screen',
            condition=IfCondition(LaunchConfiguration(switch)) if switch else None))
    return LaunchDescription(actions)
