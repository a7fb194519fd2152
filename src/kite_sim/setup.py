from glob import glob

from setuptools import find_packages, setup

package_name = 'kite_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml') + ['scenarios/README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Kite winch team',
    maintainer_email='winch-team@kite-winch.example.org',
    description='The plant that stands in for the hardware: winch, tether, glider, autopilot, wind, sensors.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim = kite_sim.nodes.sim_node:main',
        ],
    },
)
