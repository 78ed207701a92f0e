from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ibvs_tools'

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
    description='Lab tools of the stereo IBVS pipeline: topic inspector, MCAP recorder and bag tool, image fault injector.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ibvs_inspect = ibvs_tools.inspect_cli:main',
            'ibvs_record = ibvs_tools.recorder:main',
            'ibvs_bag = ibvs_tools.bag_tool:main',
            'ibvs_fault_injector = ibvs_tools.fault_injector:main',
            'ibvs_node_docs = ibvs_tools.node_docs:main',
            'ibvs_jog = ibvs_tools.jog:main'
        ],
    },
)
