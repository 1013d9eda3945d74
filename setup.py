"""ament_python package definition for railvib_ros."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'railvib_ros'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE_NAME}']),
        (f'share/{PACKAGE_NAME}', ['package.xml']),
        (f'share/{PACKAGE_NAME}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE_NAME}/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='railvib_ros developers',
    maintainer_email='railvib@example.com',
    description='Elastic-wheel railway vehicle vibration: 25-DOF model, ROS 2 nodes, analysis.',
    license='Apache-2.0',
    # optional: the design study's Dask engine (--engine processes runs without it) and long
    # rail profiles by a non-uniform FFT (the phasor table without it)
    extras_require={'test': ['pytest'], 'dask': ['dask[distributed]', 'bokeh'],
                    'nufft': ['finufft']},
    entry_points={
        'console_scripts': [
            'railvib = railvib_ros.cli.main:main',
            'track_irregularity = railvib_ros.nodes.track_irregularity:main',
            'vehicle_simulator = railvib_ros.nodes.vehicle_simulator:main',
            'bag_recorder = railvib_ros.nodes.recorder:main',
        ],
    },
)
