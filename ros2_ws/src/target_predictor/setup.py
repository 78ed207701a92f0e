from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'target_predictor'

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
    description="Estimates and predicts the target's motion in image space (none, KF, EKF, RLS).",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'target_predictor_node = target_predictor.node:main'
        ],
        'ibvs_components': [
            'target_predictor_node = target_predictor.node:TargetPredictorNode'
        ],
    },
)
