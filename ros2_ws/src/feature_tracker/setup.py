from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'feature_tracker'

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
    description="Detects the target's features in both rectified images, matches them along epipolar lines and triangulates them.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'feature_tracker_node = feature_tracker.node:main'
        ],
        'ibvs_components': [
            'feature_tracker_node = feature_tracker.node:FeatureTrackerNode'
        ],
    },
)
