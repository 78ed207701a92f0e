from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'stereo_camera'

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
    description='Stereo camera source (simulator topics, USB, files), stereo calibration and rectification.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'stereo_camera_node = stereo_camera.node:main',
            'stereo_calibrate = stereo_camera.calibrate:main'
        ],
        'ibvs_components': [
            'stereo_camera_node = stereo_camera.node:StereoCameraNode'
        ],
    },
)
