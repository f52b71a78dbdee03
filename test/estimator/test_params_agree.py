"""The node and ``tire-traction estimate`` accept and refuse the same params files (issue 22).

Each file below goes through the node's start-up (in-process: an rclpy context initialised
with ``--ros-args --params-file FILE``, so rcl's own YAML parser types the values, then
``TractionEstimator``) and through ``tire-traction estimate`` (PyYAML, the same
``config.validate_parameters``).  Both must give the same verdict and, for a refusal, name
the same parameter; estimate's refusal also says the file and the line, as the node's
``refusal_line`` does (``where_set``)."""
import re

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.context import Context  # noqa: E402

from helpers.bags import run_bag  # noqa: E402
from helpers.params_cases import CASES  # noqa: E402
from tire_traction.cli import estimate  # noqa: E402
from tire_traction.errors import ConfigurationError  # noqa: E402
from tire_traction.estimator.main import where_set  # noqa: E402
from tire_traction.estimator.node import TractionEstimator  # noqa: E402

@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    d = tmp_path_factory.mktemp('bag')
    run_bag(d, name='small', passes=[(12, 2500, 0.1, 1.8)])
    return d / 'small'


def _write(tmp_path, lines):
    f = tmp_path / 'params.yaml'
    f.write_text('/**:\n  ros__parameters:\n' + ''.join(f'    {ln}\n' for ln in lines))
    return f


def _node_verdict(f, tmp_path):
    """None when the node starts with the file, else the parameter its refusal names."""
    ctx = Context()
    argv = ['estimator', '--ros-args', '--params-file', str(f), '-p',
            'log_enabled:=false', '-p', f'log_dir:={tmp_path / "logs"}']
    rclpy.init(context=ctx, args=argv)
    try:
        try:
            node = TractionEstimator(context=ctx, start_parameter_services=False)
        except ConfigurationError as exc:
            return exc.name, str(exc), argv
        node.destroy_node()
        return None, '', argv
    finally:
        ctx.try_shutdown()


def _named(line):
    """The parameter a refusal line names first."""
    m = re.search(r"parameters? '?([A-Za-z_][\w.]*)'?", line)
    return m.group(1) if m else None


@pytest.mark.parametrize('case, lines, refused', CASES, ids=[c[0] for c in CASES])
def test_node_and_estimate_agree_on_a_params_file(ros_env, tmp_path, capfd, bag, case, lines,
                                                  refused):
    f = _write(tmp_path, lines)
    got_node, node_msg, argv = _node_verdict(f, tmp_path)
    out = tmp_path / 'est'
    rc = estimate.main([str(bag), '--params', str(f), '--out', str(out), '--quiet'])
    err = capfd.readouterr().err.strip().splitlines()
    param_refusal = [e for e in err if e.startswith('tire-traction estimate: error: parameters:')]
    if refused is None:
        assert got_node is None, (case, node_msg)
        assert not param_refusal, (case, err)
        assert rc == 0, (case, err)
        return
    assert got_node == refused, (case, got_node, node_msg)
    assert rc == 2 and len(err) == 1 and param_refusal, (case, err)
    line = param_refusal[0]
    named = _named(line.split('parameters: ', 1)[1])
    assert (named or refused) == refused and refused in line, (case, line, node_msg)
    assert not out.exists()
    src = where_set(refused, argv)          # what the node's refusal line says it came from
    if src.startswith('params file'):
        assert src in line, (case, line, src)


def test_every_declared_parameter_carries_its_spec(ros_env, tmp_path):
    """The node declares every spec'd parameter (but rclpy's own) with the descriptor its
    spec gives: the ROS type, read-only exactly when not live, the ROS range = the spec's
    bounds, the allowed text = the spec's range text, the unit in the description; unset
    ones are declared not set, and a live change of a read-only one is refused."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter

    from tire_traction.config import ALL_PARAMETERS
    types = {'double': ParameterType.PARAMETER_DOUBLE,
             'integer': ParameterType.PARAMETER_INTEGER, 'bool': ParameterType.PARAMETER_BOOL,
             'string': ParameterType.PARAMETER_STRING,
             'string_array': ParameterType.PARAMETER_STRING_ARRAY}
    ctx = Context()
    rclpy.init(context=ctx, args=['estimator', '--ros-args', '-p', 'log_enabled:=false'])
    try:
        node = TractionEstimator(context=ctx, start_parameter_services=False)
        checked = 0
        for name, s in ALL_PARAMETERS.items():
            if s.group == 'ros':
                continue
            d = node.describe_parameter(name)
            assert d.type == types[s.type] and d.read_only == (not s.live), name
            assert d.description.startswith(s.description), name
            if s.unit and s.unit != '-':
                assert d.description.endswith(f'[{s.unit}]'), name
            if s.type == 'double':
                r = d.floating_point_range[0]
                assert (r.from_value, r.to_value) == (s.min_value, s.max_value), name
            elif s.type == 'integer' and s.bounded:
                r = d.integer_range[0]
                assert (r.from_value, r.to_value) == (s.min_value, s.max_value), name
            if s.choices or s.bounded:
                assert s.range_text() in d.additional_constraints, name
            if s.default is None:
                with pytest.raises(ParameterUninitializedException):
                    node.get_parameter(name)
            elif name != 'log_enabled':                 # given on the command line
                assert node.get_parameter(name).value == s.default_value(), name
            checked += 1
        assert checked == len(ALL_PARAMETERS) - 2
        ro = next(n for n, s in ALL_PARAMETERS.items() if s.group == 'node' and not s.live)
        assert not node.set_parameters([Parameter(ro, value='x')])[0].successful
        node.destroy_node()
    finally:
        ctx.try_shutdown()
