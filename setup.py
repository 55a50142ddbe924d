"""Setuptools script of the ament_python package roll_predictor."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'roll_predictor'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    # the CommonRoad truck's parameter set (roll_predictor.plant.commonroad)
    package_data={'roll_predictor.plant': ['*.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='roll_predictor maintainers',
    maintainer_email='roll-predictor@example.com',
    description='Real-time rollover prediction for heavy trucks (3-DOF yaw-roll model + '
                'Kalman filter) as a ROS 2 Jazzy node.',
    license='Apache-2.0',
    # tests_require is gone from setuptools >= 72 (warns); the Jazzy templates use this.
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'roll_predictor_node = roll_predictor.ros.node:main',
            'roll-predictor = roll_predictor.cli:main',
        ],
    },
)
