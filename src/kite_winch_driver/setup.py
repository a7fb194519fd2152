from setuptools import find_packages, setup

package_name = 'kite_winch_driver'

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
    description='The hardware boundary: lifecycle driver, Phidget and sim backends, the last line of safety.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'winch_driver = kite_winch_driver.nodes.driver_node:main',
        ],
        'kite_winch_driver.backends': [
            'sim = kite_winch_driver.backends.sim:SimBackend',
            'phidget = kite_winch_driver.backends.phidget:PhidgetBackend',
        ],
    },
)
