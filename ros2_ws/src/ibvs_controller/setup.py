from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ibvs_controller'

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
    description='Stereo and monocular image-based visual servoing law of the 4-DOF SCARA (interaction matrices, total Jacobian, limits).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ibvs_controller_node = ibvs_controller.node:main'
        ],
        'ibvs_components': [
            'ibvs_controller_node = ibvs_controller.node:IbvsControllerNode'
        ],
    },
)
