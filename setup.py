"""ament_python set-up of kinhand_ros (the repository root is the package)."""

import glob

from setuptools import find_packages, setup

PACKAGE = 'kinhand_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/params', glob.glob('params/*.yaml') + glob.glob('params/*.xml')),
        (f'share/{PACKAGE}/launch', glob.glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='kinhand_ros developers',
    maintainer_email='kinhand@example.org',
    description='Corrects the hand and wrist joints of Kinect-style body trackers.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'corrector = kinhand_ros.node:main',
            'azure_kinect_bridge = kinhand_ros.azure_kinect_bridge:main',
        ],
    },
)
