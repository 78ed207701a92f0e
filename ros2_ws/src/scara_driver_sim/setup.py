from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'scara_driver_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Stereo IBVS maintainers',
    maintainer_email='ibvs@example.com',
    description='SCARA driver node: PyBullet simulator backend (robot, stereo cameras, moving parts, sim clock) or serial bridge to hardware.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'scara_driver_node = scara_driver_sim.node:main',
            'scara_firmware_emulator = scara_driver_sim.firmware_emulator:main',
            'scara_firmware_sim = scara_driver_sim.firmware_sim:main'
        ],
        'ibvs_components': [
            'scara_driver_node = scara_driver_sim.node:make_driver'
        ],
    },
)
