"""Start the kinhand_ros corrector with its parameters and optional topic remappings.

    ros2 launch kinhand_ros corrector.launch.py \
        depth:=/kinect2/sd/image_depth_rect camera_info:=/kinect2/sd/camera_info \
        skeleton:=/body_tracker/skeleton

Every topic argument names the topic that the node's default input or output maps to.
``fastdds_profile`` is the Fast DDS profile the node loads (default: the one already in
FASTRTPS_DEFAULT_PROFILES_FILE, else the installed params/fastdds_kinect.xml, whose 16 MB
shared-memory segment holds depth images); the camera driver must load it too. Include
this file from the driver's launch file to give both the same.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import EnvironmentVariable, LaunchConfiguration
from launch_ros.actions import Node

REMAPPED = {
    'depth': ('depth/image_raw', 'depth/image_raw'),
    'camera_info': ('depth/camera_info', 'depth/camera_info'),
    'skeleton': ('skeleton', 'skeleton'),
    'body_index': ('body_index/image_raw', 'body_index/image_raw'),
    'skeleton_corrected': ('skeleton_corrected', 'skeleton_corrected'),
}


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and the corrector node."""
    share = get_package_share_directory('kinhand_ros')
    default_params = os.path.join(share, 'params', 'corrector.yaml')
    default_profile = EnvironmentVariable(
        'FASTRTPS_DEFAULT_PROFILES_FILE',
        default_value=os.path.join(share, 'params', 'fastdds_kinect.xml'))
    arguments = [
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='YAML file with the corrector parameters'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of the corrector node'),
        DeclareLaunchArgument('fastdds_profile', default_value=default_profile,
                              description='Fast DDS profile (FASTRTPS_DEFAULT_PROFILES_FILE) '
                              'of every process this launch starts'),
        SetEnvironmentVariable('FASTRTPS_DEFAULT_PROFILES_FILE',
                               LaunchConfiguration('fastdds_profile')),
    ]
    arguments += [DeclareLaunchArgument(name, default_value=default,
                                        description=f'Topic for the node\'s {topic}')
                  for name, (topic, default) in REMAPPED.items()]
    corrector = Node(
        package='kinhand_ros',
        executable='corrector',
        name='corrector',
        namespace=LaunchConfiguration('namespace'),
        parameters=[LaunchConfiguration('params_file')],
        remappings=[(topic, LaunchConfiguration(name))
                    for name, (topic, _) in REMAPPED.items()],
        output='screen',
        emulate_tty=True,
    )
    return LaunchDescription(arguments + [corrector])
