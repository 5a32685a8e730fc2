# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Launch the transmissibility node (and optionally the simulated rig) in the /wbv graph."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """
    Transmissibility, prediction and comfort nodes; rig:=true adds the simulated rig.

    One ``model`` argument (default 'rig', the simulated rig's seated chain) goes to the rig
    and to the prediction node, so that with the defaults the prediction is the rig's own
    body (every axis predicted); give a catalog name or model file for a real subject.
    """
    share = get_package_share_directory('wbv_ros')
    params = os.path.join(share, 'config', 'transmissibility.yaml')
    prediction = os.path.join(share, 'config', 'prediction.yaml')
    comfort = os.path.join(share, 'config', 'comfort.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('rig', default_value='false',
                              description='also start the simulated rig'),
        DeclareLaunchArgument('params_file', default_value=params,
                              description='transmissibility node parameters'),
        Node(package='wbv_ros', executable='transmissibility_node',
             name='wbv_transmissibility', parameters=[LaunchConfiguration('params_file')],
             output='screen'),
        DeclareLaunchArgument('predict', default_value='true',
                              description='also start the prediction node'),
        DeclareLaunchArgument('model', default_value='rig',
                              description="body model of the rig and the prediction: 'rig' "
                                          '(seated chain), a catalog name or a model file'),
        Node(package='wbv_ros', executable='prediction_node', name='wbv_prediction',
             parameters=[prediction, {'model': LaunchConfiguration('model')}],
             condition=IfCondition(LaunchConfiguration('predict')), output='screen'),
        Node(package='wbv_ros', executable='comfort_node', name='wbv_comfort',
             parameters=[comfort], output='screen'),
        Node(package='wbv_ros', executable='simulated_rig_node', name='wbv_simulated_rig',
             parameters=[{'model': LaunchConfiguration('model')}],
             condition=IfCondition(LaunchConfiguration('rig')), output='screen'),
    ])
