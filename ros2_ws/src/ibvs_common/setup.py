from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ibvs_common'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'ibvs_common': ['fastdds_localhost.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Stereo IBVS maintainers',
    maintainer_email='ibvs@example.com',
    description='ROS environment (LOCALHOST discovery, domain id, Fast DDS profile), node runner, parameter and diagnostics helpers shared by every node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ibvs_ros_env = ibvs_common.ros_env:main'
        ],
    },
)
