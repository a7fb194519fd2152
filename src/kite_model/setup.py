from setuptools import find_packages, setup

package_name = 'kite_model'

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
    description='The winch and its hardware as plain Python: parameters, conversions, the message contract.',
    license='Apache-2.0',
)
