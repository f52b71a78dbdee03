"""Install script for the ``tire_traction`` ament_python package.

Two ways in, both from this one file:

* the ROS way, ``colcon build`` -> ``install/tire_traction/lib/tire_traction/<exe>``
  (setup.cfg points the scripts there, which is where ``ros2 run`` looks), plus the
  ament index marker and ``share/tire_traction/package.xml``;
* the pip way, ``pip install -e .`` -> console scripts in the venv's ``bin/``.

Both install ``tire_traction/schemas/*.schema.json`` (package data) beside the modules.
"""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'tire_traction'
here = os.path.dirname(os.path.abspath(__file__))


def _files(pattern):
    """Files (not directories) matching ``pattern`` under the source tree, relative, sorted.

    Absent directories give an empty list, so a checkout without bags or config
    still builds.
    """
    found = glob(os.path.join(here, pattern))
    return sorted(os.path.relpath(p, here) for p in found if os.path.isfile(p))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]
for dest, pattern in (
    ('share/' + package_name + '/bags/plowing_u650', 'bags/plowing_u650/*'),
    ('share/' + package_name + '/bags/mfwd_tractor', 'bags/mfwd_tractor/*'),
    ('share/' + package_name + '/bags/field_zones', 'bags/field_zones/*'),
    ('share/' + package_name + '/config', 'config/*.yaml'),
    ('share/' + package_name + '/launch', 'launch/*.launch.py'),
):
    files = _files(pattern)
    if files:
        data_files.append((dest, files))

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(include=[package_name, package_name + '.*']),
    # the JSON Schemas of the --json documents (tire_traction.schemas, docs/json.md)
    package_data={package_name + '.schemas': ['*.schema.json']},
    data_files=data_files,
    install_requires=[
        'setuptools',
        'numpy',
        'scipy',
        'mcap',
        'mcap-ros2-support',
        'zstandard',
        'rosbags',
        'pyyaml',
        'matplotlib',
        'tqdm',
        'pyproj',
    ],
    # jsonschema: only tire_traction.schemas.validate / errors need it (the tests do)
    extras_require={'test': ['pytest', 'pytest-xdist', 'hypothesis', 'jsonschema>=4.18',
                             'referencing'],
                    'schemas': ['jsonschema>=4.18', 'referencing'],
                    # tire-traction season --scheduler (docs/season.md); make test installs it
                    'season': ['dask==2026.8.0', 'distributed==2026.8.0']},
    zip_safe=True,
    maintainer='tire_traction maintainers',
    maintainer_email='tire_traction@example.com',
    description='Tyre traction on deformable soil: model, rclpy estimator node, '
                'rosbag2/MCAP replay and playback.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'estimator = tire_traction.estimator.main:main',
            'replay = tire_traction.cli.replay:main',
            'estimate = tire_traction.cli.estimate:main',
            'play = tire_traction.cli.play:main',
            'season = tire_traction.cli.season:main',
            'tire-traction = tire_traction.cli.main:main',
        ],
    },
)
