"""What a user installs: package.xml's rosdep keys are keys that rosdistro really has, every
third-party package the code imports is covered by one, and a non-editable pip install run
from another directory finds its bundled bag (installed under share/tire_traction/)."""
import ast
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: rosdep keys of ros/rosdistro rosdep/python.yaml at commit 662921b9 (2026-08-22), looked up
#: when package.xml was written: the key and what it installs
ROSDEP_PYTHON_KEYS = {
    'python3-numpy': 'numpy', 'python3-scipy': 'scipy', 'python3-yaml': 'yaml',
    'python3-matplotlib': 'matplotlib', 'python3-tqdm': 'tqdm',
    'python3-rosbags-pip': 'rosbags (pip)', 'mcap-ros2-support': 'mcap-ros2-support (pip)',
    'python3-pytest': 'pytest', 'python3-hypothesis': 'hypothesis',
    # looked up at ros/rosdistro 8468e88cc (2026-12): debian/ubuntu python3-jsonschema
    'python3-jsonschema': 'jsonschema',
    # looked up at ros/rosdistro 8468e88cc (2026-08-22): debian/ubuntu python3-pyproj
    'python3-pyproj': 'pyproj',
}
#: ROS packages (released in Jazzy: jazzy/distribution.yaml)
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'geometry_msgs',
                'sensor_msgs', 'nav_msgs', 'diagnostic_msgs', 'rosgraph_msgs',
                'ament_index_python', 'launch', 'launch_ros'}
#: import name -> the package.xml dependency that provides it
IMPORT_TO_KEY = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
    'rosbags': 'python3-rosbags-pip', 'mcap': 'mcap-ros2-support',
    'mcap_ros2': 'mcap-ros2-support', 'zstandard': 'mcap-ros2-support',
    'lz4': 'mcap-ros2-support', 'pyproj': 'python3-pyproj',
}
#: imported by an optional part only (tire_traction.schemas.validate): a test_depend and a
#: setup.py extra, not an exec_depend, imported inside functions
OPTIONAL_IMPORTS = {'jsonschema': 'python3-jsonschema',
                    # comes with jsonschema >= 4.18 (the $ref between bundled schemas)
                    'referencing': 'python3-jsonschema'}
#: imported by an optional part only, from pip (no rosdep key checked): the setup.py extra
#: that installs it (requirements.txt pins it for make test)
PIP_EXTRAS = {'distributed': 'season'}     # tire-traction season --scheduler (docs/season.md)


def _deps():
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.tag: None for e in root}, {
        tag: [e.text for e in root.findall(tag)]
        for tag in ('exec_depend', 'test_depend', 'depend', 'build_depend')}


def test_package_xml_keys_exist_in_rosdistro():
    _, deps = _deps()
    for tag, keys in deps.items():
        for key in keys:
            assert key in ROSDEP_PYTHON_KEYS or key in ROS_PACKAGES, f'{tag} {key}'


def test_every_third_party_import_is_a_dependency():
    _, deps = _deps()
    have = set(deps['exec_depend'])
    found = set()
    for p in (REPO / 'tire_traction').rglob('*.py'):
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, ast.Import):
                found.update(a.name.split('.')[0] for a in n.names)
            elif isinstance(n, ast.ImportFrom) and not n.level and n.module:
                found.add(n.module.split('.')[0])
    found -= set(sys.stdlib_module_names) | {'tire_traction', '__future__'}
    for mod, key in OPTIONAL_IMPORTS.items():
        assert key in deps['test_depend'], f'{mod}: add <test_depend>{key}'
        assert re.search(rf"'{mod}(>=[\d.]+)?'", (REPO / 'setup.py').read_text()), \
            f'{mod}: a setup.py extra'
        found.discard(mod)
    for mod, extra in PIP_EXTRAS.items():
        assert f"'{extra}': ['dask==" in (REPO / 'setup.py').read_text(), mod
        assert f'{mod}==' in (REPO / 'requirements.txt').read_text(), mod
        found.discard(mod)
    for mod in sorted(found):
        if mod in ROS_PACKAGES:
            assert mod in have, f'{mod} imported but not an exec_depend'
            continue
        assert mod in IMPORT_TO_KEY, f'{mod}: imported, no rosdep key known for it'
        assert IMPORT_TO_KEY[mod] in have, f'{mod}: add <exec_depend>{IMPORT_TO_KEY[mod]}'


def test_setup_install_requires_cover_the_imports():
    setup = (REPO / 'setup.py').read_text()
    for pkg in ('numpy', 'scipy', 'mcap', 'mcap-ros2-support', 'rosbags', 'pyyaml',
                'matplotlib', 'tqdm', 'pyproj'):
        assert f"'{pkg}'" in setup, pkg


def test_non_editable_install_finds_its_bag_from_another_directory(tmp_path):
    """pip install (not editable) into a prefix, then from an unrelated directory: the
    bundled bag is found under <prefix>/share/tire_traction/bags and scores as in the
    source tree."""
    prefix = tmp_path / 'prefix'
    # from a copy of the tree: setuptools writes build/ and tire_traction.egg-info into the
    # directory it builds, which would land in the work tree while test_ros_layout.py checks
    # (on the other worker) that a build writes nothing there
    src = tmp_path / 'src'
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        '.git', '.venv', 'build', 'install', 'log', 'out', '__pycache__', '*.egg-info',
        '.pytest_cache', '.hypothesis'))
    r = subprocess.run([sys.executable, '-m', 'pip', 'install', '--no-deps', '--ignore-installed',
                        '--quiet', '--prefix', str(prefix), str(src)],
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    site = next(prefix.glob('lib/python*/site-packages'))
    assert (site / 'tire_traction' / 'cli' / 'demo.py').is_file()
    assert not (site / 'bags').exists()
    elsewhere = tmp_path / 'elsewhere'
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH')}
    env['PYTHONPATH'] = str(site)
    code = ('import sys, tire_traction, tire_traction.resources as r; '
            'sys.prefix = sys.argv[1]; '
            'print(tire_traction.__file__); print(r.bag_path())')
    r = subprocess.run([sys.executable, '-c', code, str(prefix)], cwd=elsewhere, env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    pkg_file, bag = r.stdout.split()
    assert pkg_file.startswith(str(site))
    assert Path(bag) == prefix / 'share' / 'tire_traction' / 'bags' / 'plowing_u650'
    assert (Path(bag) / 'metadata.yaml').is_file()
    # the installed copy scores the installed bag (the demo's last step), from elsewhere
    out = tmp_path / 'scores.json'
    r = subprocess.run([sys.executable, '-m', 'tire_traction.cli.replay', bag, '--quiet',
                        '--json', str(out)], cwd=elsewhere, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    import json
    m = json.loads(out.read_text())['metrics']['elliptic']
    assert m['mad_n'] == pytest.approx(307.2, abs=0.1)
