"""ament_python packaging for tank_slosh_ros.

ROS 2 client libraries and message packages are deliberately *not* listed in
``install_requires``: a user with an apt-installed ROS 2 Jazzy must not get a second rclpy
from PyPI.  The Makefile installs the PyPI wheels from ``requirements-ros.txt`` instead.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'tank_slosh_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.*')),
        # ``ros2 run tank_slosh_ros monitor`` after colcon: package-private, never on PATH
        ('lib/tank_slosh_ros', ['scripts/monitor']),
    ],
    python_requires='>=3.10',
    install_requires=[
        'setuptools',
        'numpy>=1.26',
        'scipy>=1.11',
        'scikit-fem>=10.0',
        'triangle>=20230923',
        'matplotlib>=3.8',
        'PyYAML>=6.0',
        'numba>=0.60,<0.69',        # minor-fenced: kernels with _nrt=False (test_kernels_nrt)
        'rosbags>=0.11.9,<0.12',    # minor-fenced: bag.mcap, bag.reader use its internals
        'mcap>=1.1',                # bag.mcap_chunks: chunk indexes of the summary (public)
        'zstandard>=0.22',          # bag.mcap_chunks: MCAP chunk compressions
        'lz4>=4.3',
        'ruamel.yaml>=0.18',        # calibrate: the new parameter file, comments kept
        'ruamel.yaml.clib>=0.2.8',  # rosbags' metadata.yaml through the C loader (faster)
        'orjson>=3.12',             # the table's floats (bag.outputs._csv_rows: its layout)
        'tqdm>=4.66',
        'dask[distributed]>=2024.1',
        'threadpoolctl>=3.1',
    ],
    extras_require={
        'test': [
            'pytest>=8.0',
            'hypothesis>=6.100',
            'shapely>=2.0',             # an independent polygon clipping of the sections
            'ruff>=0.5',
        ],
    },
    zip_safe=True,
    maintainer='tank_slosh_ros maintainers',
    maintainer_email='maintainers@tank-slosh-ros.invalid',
    description='Real-time rollover monitor for partially filled tank vehicles.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'tank-slosh = tank_slosh_ros.cli:entry',
            'tank_slosh_monitor = tank_slosh_ros.cli:monitor_entry',
        ],
    },
)
