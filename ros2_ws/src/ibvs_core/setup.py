from setuptools import find_packages, setup

PACKAGE = 'ibvs_core'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Stereo IBVS maintainers',
    maintainer_email='ibvs@example.com',
    description='ROS-free core of the stereo IBVS product: the error hierarchy, input validation, safe file I/O, matched stereo features and the target prediction.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
