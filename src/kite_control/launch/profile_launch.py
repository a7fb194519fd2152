"""Shared helper of the thin `ros2 launch` files: one Node action per node of a kite up profile.

For full ROS 2 installs only (the launch packages are not installable from the wheels this repository
builds with, so these files are not executed by the tests). `kite up` does the same plus the
lifecycle bring-up, the watch on dead nodes and the safe shutdown order; prefer it.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node

from kite_common.yamlfile import load_yaml


def _nodes(context, profile_name):
    share = get_package_share_directory('kite_control')
    profile = load_yaml(os.path.join(share, 'profiles', f'{profile_name}.yaml')).data  # bounded: no alias bombs
    record = LaunchConfiguration('record').perform(context)
    nodes = list(profile['nodes'])
    if record:
        nodes.insert(0, {'name': 'recorder', 'package': 'kite_control', 'executable': 'recorder',
                         'parameters': {'output_dir': record}})
    actions = []
    for n in nodes:
        params = dict(n.get('parameters') or {})
        if n['name'] == 'winch_driver':
            params['autostart'] = True  # no kite up here to drive the lifecycle
        cls = LifecycleNode if n.get('lifecycle') else Node
        kwargs = {'namespace': ''} if cls is LifecycleNode else {}
        actions.append(cls(package=n['package'], executable=n['executable'], name=n['name'],
                           parameters=[params], output='screen', **kwargs))
    return actions


def profile_launch(profile_name):
    return LaunchDescription([
        DeclareLaunchArgument('record', default_value='', description='bag folder root (empty: no recorder)'),
        OpaqueFunction(function=_nodes, args=[profile_name]),
    ])
