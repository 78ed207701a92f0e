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
    description='Launcher and launch profiles of the stereo IBVS pipeline (separate processes, namespaces).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ibvs_launch = ibvs_bringup.launcher:main',
            'ibvs_composed = ibvs_bringup.composed:main'
        ],
    },
)
