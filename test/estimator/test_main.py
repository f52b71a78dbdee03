"""The node's command line (``tire_traction.estimator.main``), ROS-free parts: what it reads
of the ``--ros-args`` sections, and that importing it loads nothing heavy (its signal
handlers go in before rclpy, numpy or the package's config are imported)."""
import subprocess
import sys

import pytest

from tire_traction.estimator.main import (node_fqn, params_files, parse_cli, refusal_line,
                                          where_set)
from tire_traction.errors import ConfigurationError


def _loaded_after(module, prefixes):
    code = (f'import sys, {module}; '
            f'print(sorted(k for k in sys.modules if k.startswith({tuple(prefixes)!r})))')
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_importing_main_loads_no_rclpy_numpy_or_config():
    assert _loaded_after('tire_traction.estimator.main',
                         ('rclpy', 'numpy', 'tire_traction.config')) == '[]'


def test_importing_the_node_loads_only_what_the_subscriptions_need():
    """What the node's module imports is what its first step (declare the node parameters,
    subscribe) needs: not numpy, the model, the core, the outputs, the bag writer."""
    pytest.importorskip('rclpy')
    assert _loaded_after('tire_traction.estimator.node', (
        'numpy', 'scipy', 'tire_traction.model', 'tire_traction.estimator.core',
        'tire_traction.estimator.outputs', 'tire_traction.bagio', 'tire_traction.analysis',
        'dataclasses', 'argparse')) == '[]'


def test_node_fqn_follows_the_namespace_and_name_remaps_for_this_node_only():
    assert node_fqn(['estimator']) == '/tire_traction_estimator'
    assert node_fqn(['estimator', '--ros-args', '-r', '__ns:=/tractor1']) == \
        '/tractor1/tire_traction_estimator'
    assert node_fqn(['estimator', '--ros-args', '-r', '__ns:=tractor1', '-r',
                     'tire_traction_estimator:__node:=est']) == '/tractor1/est'
    # a remap aimed at another node, or outside --ros-args, changes nothing
    assert node_fqn(['estimator', '--ros-args', '-r', 'other:__node:=x', '--', '-r',
                     '__ns:=/y']) == '/tire_traction_estimator'


def test_params_files_and_where_set_read_only_the_ros_args_sections(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    qos_depth: 5\n    soil:\n      k: 2.0\n')
    argv = ['estimator', '--params-file', 'not-this.yaml', '--ros-args', '--params-file',
            str(f), '-p', 'frame_id:=x']
    assert params_files(argv) == [str(f)]
    assert where_set('qos_depth', argv) == f'params file {f} line 3'
    assert where_set('soil.k', argv) == f'params file {f} line 5'
    assert where_set('frame_id', argv) == '-p frame_id:=x'
    assert where_set('log_dir', argv) == ''
    # the last source in the command line wins, as rcl applies them
    assert where_set('qos_depth', argv + ['-p', 'qos_depth:=7']) == '-p qos_depth:=7'
    line = refusal_line(ConfigurationError('parameter qos_depth = 0 is out of range',
                                           'qos_depth'), argv + ['-p', 'qos_depth:=0'])
    assert line == ('tire_traction_estimator: error: parameter qos_depth = 0 is out of range '
                    '(-p qos_depth:=0)')


def test_parse_cli_refuses_in_one_line():
    assert parse_cli([]).executor is None
    assert parse_cli(['--executor', 'single']).executor == 'single'
    try:
        parse_cli(['--executor', 'fast'])
    except ConfigurationError as exc:
        assert 'fast' in str(exc) and '\n' not in str(exc)
    else:
        raise AssertionError('--executor fast accepted')
