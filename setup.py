# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Build and install wbv_ros (ament_python; also a plain pip package)."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'wbv_ros'
share = os.path.join('share', package_name)

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (share, ['package.xml', 'LICENSE']),
        (os.path.join(share, 'config'), glob('config/*.yaml')),
        (os.path.join(share, 'config', 'models'), glob('config/models/*.yaml')),
        (os.path.join(share, 'launch'), glob('launch/*.launch.py')),
    ],
    package_data={package_name: ['py.typed',  # PEP 561: the annotations are for users too
                                 'config/*.yaml', 'config/models/*.yaml',
                                 'offline/templates/*.html',
                                 # dashboard_node's page and its vendored uPlot (offline)
                                 'nodes/web/*.*', 'nodes/web/vendor/uplot/*']},
    # rclpy and the message packages come from ROS (apt, or the 'ros' extra from PyPI): they
    # are not hard requirements, so a colcon build never pulls in a second rclpy.
    install_requires=[
        'numpy>=1.24',
        'scipy>=1.10',
        'pyyaml>=6',
        'matplotlib>=3.6',
        'rosbags>=0.11',
        'apsw>=3.40',      # rosbags' sqlite3 binding, read directly (offline/bag.py)
        'tqdm>=4.60',
        'jinja2>=3.1',     # HTML reports
        'aiohttp>=3.9',    # dashboard_node's web server
    ],
    extras_require={
        'ros': [
            'ros-jazzy-rclpy==7.1.6',
            'ros-jazzy-common-interfaces==5.3.6',
            'ros-jazzy-rmw-fastrtps-cpp==8.4.3',
        ],
        # dask: the test suite also runs identification on a local dask.distributed cluster.
        # playwright: the browser tests drive Debian's /usr/bin/chromium (never its own download).
        # ruff and mypy: test_tooling.py runs them (ruff.toml, mypy.ini).
        # atheris: bench/fuzz.py, the bounded coverage-guided run of the input readers.
        'test': ['pytest>=7', 'hypothesis>=6', 'colcon-core', 'colcon-ros', 'flake8>=6',
                 'dask[distributed]>=2024.1', 'playwright>=1.40', 'ruff>=0.6', 'mypy>=1.10',
                 'atheris>=2.3'],
        'dask': ['dask[distributed]>=2024.1'],
    },
    zip_safe=True,
    maintainer='wbv_ros developers',
    maintainer_email='dev@wbv-ros.invalid',
    description='Live whole-body-vibration monitoring for ROS 2 Jazzy.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'wbv-ros = wbv_ros.cli:main',
            'transmissibility_node = wbv_ros.nodes.transmissibility:main',
            'simulated_rig_node = wbv_ros.nodes.rig:main',
            'prediction_node = wbv_ros.nodes.prediction:main',
            'comfort_node = wbv_ros.nodes.comfort:main',
            'diagnosis_node = wbv_ros.nodes.diagnosis:main',
            'dashboard_node = wbv_ros.nodes.dashboard:main',
        ],
    },
)
