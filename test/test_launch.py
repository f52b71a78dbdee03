"""launch/estimator.launch.py, written against the Jazzy launch API.  ros2launch is not on
PyPI, so the file is executed here against recording stand-ins of the launch classes it
uses (same names and keyword arguments as launch 3.4 / launch_ros 0.26, Jazzy): the
arguments it declares and the node it starts are checked; test_ros_layout.py checks that
colcon installs it to share/tire_traction/launch."""
import ast
import importlib.util
import sys
import types
from pathlib import Path

import pytest

LAUNCH = Path(__file__).resolve().parents[1] / 'launch' / 'estimator.launch.py'


class _Rec:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stub(monkeypatch):
    mods = {}

    def mod(name, **attrs):
        m = types.ModuleType(name)
        for k, v in attrs.items():
            setattr(m, k, v)
        mods[name] = m
        monkeypatch.setitem(sys.modules, name, m)
        return m

    classes = {n: type(n, (_Rec,), {}) for n in (
        'LaunchDescription', 'DeclareLaunchArgument', 'LaunchConfiguration', 'Node',
        'ParameterValue')}
    mod('launch', LaunchDescription=classes['LaunchDescription'])
    mod('launch.actions', DeclareLaunchArgument=classes['DeclareLaunchArgument'])
    mod('launch.substitutions', LaunchConfiguration=classes['LaunchConfiguration'])
    mod('launch_ros')
    mod('launch_ros.actions', Node=classes['Node'])
    mod('launch_ros.parameter_descriptions', ParameterValue=classes['ParameterValue'])
    mod('ament_index_python')
    mod('ament_index_python.packages',
        get_package_share_directory=lambda pkg: f'/opt/share/{pkg}')
    return classes


def test_launch_file_compiles_and_imports_only_the_launch_api():
    tree = ast.parse(LAUNCH.read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported == {'ament_index_python.packages', 'launch', 'launch.actions',
                        'launch.substitutions', 'launch_ros.actions',
                        'launch_ros.parameter_descriptions'}


def test_launch_description(monkeypatch):
    cls = _stub(monkeypatch)
    spec = importlib.util.spec_from_file_location('estimator_launch', LAUNCH)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    ld = m.generate_launch_description()
    assert isinstance(ld, cls['LaunchDescription'])
    entities = ld.args[0]
    decl = {e.args[0]: e.kwargs for e in entities if isinstance(e, cls['DeclareLaunchArgument'])}
    assert set(decl) == {'namespace', 'params_file', 'log_dir', 'use_sim_time'}
    assert decl['params_file']['default_value'] == \
        '/opt/share/tire_traction/config/u650_sandy_loam.yaml'
    assert decl['namespace']['default_value'] == ''
    assert decl['use_sim_time']['default_value'] == 'false'
    assert all(d.get('description') for d in decl.values())
    node, = [e for e in entities if isinstance(e, cls['Node'])]
    k = node.kwargs
    assert (k['package'], k['executable'], k['name']) == \
        ('tire_traction', 'estimator', 'tire_traction_estimator')
    assert k['namespace'].args == ('namespace',)
    params_file, overrides = k['parameters']
    assert params_file.args == ('params_file',)
    assert overrides['log_dir'].args[0].args == ('log_dir',)
    assert overrides['use_sim_time'].kwargs['value_type'] is bool
    # the executable the launch file names is an entry point of the package
    setup = (LAUNCH.parents[1] / 'setup.py').read_text()
    assert "'estimator = tire_traction.estimator.main:main'" in setup


@pytest.mark.parametrize('name', ['estimator.launch.py'])
def test_setup_installs_the_launch_files(name):
    setup = (LAUNCH.parents[1] / 'setup.py').read_text()
    assert "'/launch', 'launch/*.launch.py'" in setup
    assert (LAUNCH.parent / name).is_file()
