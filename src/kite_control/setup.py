from glob import glob

from setuptools import find_packages, setup

package_name = 'kite_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the console's page and its vendored chart library (served by the console node)
    package_data={'kite_control': ['console/static/*.*', 'console/static/vendor/uplot/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/profiles', glob('config/profiles/*.yaml')),
        # thin `ros2 launch` files of the same profiles, for full ROS installs
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Kite winch team',
    maintainer_email='winch-team@kite-winch.example.org',
    description='Estimator, phase controller, MAVLink bridge, operator console and recorder: the runtime nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'estimator = kite_control.nodes.estimator_node:main',
            'controller = kite_control.nodes.controller_node:main',
            'estimator_controller = kite_control.nodes.estimator_controller_node:main',
            'mavlink_bridge = kite_control.nodes.bridge_node:main',
            'console = kite_control.nodes.console_node:main',
            'recorder = kite_control.nodes.recorder_node:main',
        ],
    },
)
