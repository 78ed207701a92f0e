from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ibvs_experiments'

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
    description='Experiment runners of the stereo IBVS pipeline: simulated pick and place, Table 1, fault suite, safety trials.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_setpoint = ibvs_experiments.sim_setpoint:main',
            'ibvs_pick_place = ibvs_experiments.pick_and_place:main',
            'ibvs_table1 = ibvs_experiments.table1:main',
            'ibvs_safety_trials = ibvs_experiments.safety_trials:main',
            'ibvs_fault_suite = ibvs_experiments.fault_suite:main',
            'ibvs_summary = ibvs_experiments.summary:main'
        ],
    },
)
