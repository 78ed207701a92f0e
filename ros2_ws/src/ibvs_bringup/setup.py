from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ibvs_bringup'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Stereo IBVS maintainers',
    maintainer_email='ibvs@example.com',
    description='Launcher, profiles and lab tools of the stereo IBVS pipeline.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ibvs_launch = ibvs_bringup.launcher:main',
            'sim_setpoint = ibvs_bringup.sim_setpoint:main',
            'ibvs_pick_place = ibvs_bringup.pick_and_place:main',
            'ibvs_table1 = ibvs_bringup.table1:main',
            'ibvs_inspect = ibvs_bringup.inspect_cli:main',
            'ibvs_record = ibvs_bringup.recorder:main',
            'ibvs_bag = ibvs_bringup.bag_tool:main',
            'ibvs_fault_injector = ibvs_bringup.fault_injector:main',
            'ibvs_safety_trials = ibvs_bringup.safety_trials:main',
            'ibvs_fault_suite = ibvs_bringup.fault_suite:main'
        ],
    },
)
