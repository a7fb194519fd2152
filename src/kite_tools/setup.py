from setuptools import find_packages, setup

package_name = 'kite_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Kite winch team',
    maintainer_email='winch-team@kite-winch.example.org',
    description='The kite command line: up, sim, replay, report, identify, run, nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'kite = kite_tools.cli.main:main',
        ],
    },
)
