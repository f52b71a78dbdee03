"""One parameter spec (issue 22): every parameter is a config.spec.ParamSpec; the check of a
value, the text of a range, the live set, the node's descriptors, ``tire-traction params``
and docs/node.md's tables all come from it."""
import ast
import math
from pathlib import Path

import pytest

from tire_traction.config import (ALL_PARAMETERS, IDENTIFY_PARAMETERS, LIVE_NODE_PARAMETERS,
                                  NODE_PARAMETERS, PARAMETERS, VEHICLE_PARAMETERS, ParamSpec,
                                  check_value, range_text)
from tire_traction.config.spec import GROUPS, TYPES
from tire_traction.errors import ParameterError

REPO = Path(__file__).resolve().parents[2]


def _d(lo, hi, lo_inc=True, hi_inc=True, unit='m'):
    return ParamSpec('x.d', 'double', 1.0, unit, 'a number', lo, hi, lo_inc, hi_inc,
                     group='model')


def _refused(spec, value, words, **kw):
    with pytest.raises(ParameterError) as e:
        check_value(spec, value, **kw)
    msg = str(e.value)
    assert e.value.name == spec.name and f'parameter {spec.name}' in msg and '\n' not in msg
    assert words in msg, msg
    return msg


def test_range_text_by_hand():
    assert range_text(_d(0, 20, lo_inc=False)) == '(0, 20] m'
    assert range_text(_d(-0.5, 0.5, unit='-')) == '[-0.5, 0.5] -'
    assert range_text(_d(0.001, 10), unit=False) == '[0.001, 10]'
    assert range_text(_d(None, 5, hi_inc=False)) == '(-inf, 5) m'
    assert range_text(_d(1e-3, 1e6, lo_inc=False)) == '(0.001, 1e+06] m'
    assert range_text(ParamSpec('x.s', 'string', 'a', choices=('a', 'b'), group='model')) == \
        "one of 'a', 'b'"
    assert range_text(ParamSpec('x.t', 'string', '', group='node')) == ''
    assert VEHICLE_PARAMETERS['axle.rear.wheels'].range_text() == '[1, 8]'


@pytest.mark.parametrize('lo_inc, hi_inc', [(True, True), (False, True), (True, False),
                                            (False, False)])
def test_each_end_is_as_inclusive_as_the_spec_says(lo_inc, hi_inc):
    s = _d(0.0, 2.0, lo_inc, hi_inc)
    for v, ok in ((0.0, lo_inc), (2.0, hi_inc), (1.0, True), (-1e-12, False),
                  (2.0 + 1e-12, False)):
        if ok:
            assert check_value(s, v) == v
        else:
            _refused(s, v, f'is out of range: allowed {s.range_text()}')


def test_numbers_types_nan_inf():
    s = _d(0.0, 10.0)
    assert check_value(s, 3) == 3.0 and type(check_value(s, 3)) is float   # int for a double
    for bad in ('3', True, None, [1.0]):
        _refused(s, bad, 'must be a number in [0, 10] m')
    for bad in (math.nan, math.inf, -math.inf):
        _refused(s, bad, 'must be finite, in [0, 10] m')
    i = NODE_PARAMETERS['smoothing_window']
    assert check_value(i, 4) == 4 and check_value(i, 4.0) == 4      # a Python caller's 4.0
    _refused(i, 4.0, 'must be an integer', strict=True)            # as ROS types 4.0
    _refused(i, 2.5, 'must be an integer')
    _refused(i, 0, 'is out of range: allowed [1, 10000]')
    _refused(i, True, 'must be an integer')


def test_strings_choices_bools_lists():
    k = NODE_PARAMETERS['wheel_speed_type']
    assert check_value(k, 'twist') == 'twist'
    _refused(k, 'Twist', "is not allowed: one of 'joint_state', 'twist'")
    _refused(k, 3, 'is not allowed')
    _refused(NODE_PARAMETERS['frame_id'], 3, 'must be a string')
    _refused(NODE_PARAMETERS['log_enabled'], 1, 'must be true or false')
    j = VEHICLE_PARAMETERS['axle.rear.joints']
    assert check_value(j, ['a', ' b ', '']) == ('a', 'b')
    assert check_value(j, 'a, b') == ('a', 'b')                      # a Python caller's
    _refused(j, 'a, b', 'must be a list of joint names', strict=True)  # as the node does
    _refused(j, ['a', 'a'], "'a' is listed twice")
    _refused(j, [1], 'must be a list of joint names')
    assert check_value(j, None) is None                             # unset
    p = IDENTIFY_PARAMETERS['identify.parameters']
    assert check_value(p, 'soil.k, soil.n', strict=True) == ('soil.k', 'soil.n')  # comma_list


def test_every_parameter_is_one_spec_and_its_default_passes_its_own_check():
    """All groups in one table, no name twice, every default valid as a params file would
    type it (an unset one is None), every double bounded on both sides (the node's NaN/inf
    refusal is the ROS range check), the dotted names in the group they start with."""
    assert set(ALL_PARAMETERS) == (set(PARAMETERS) | set(NODE_PARAMETERS)
                                   | set(VEHICLE_PARAMETERS) | set(IDENTIFY_PARAMETERS)
                                   | {'use_sim_time', 'start_type_description_service'})
    assert {s.group for s in ALL_PARAMETERS.values()} == set(GROUPS)
    for name, s in ALL_PARAMETERS.items():
        assert type(s) is ParamSpec and s.name == name and s.type in TYPES and s.description
        v = s.default_value()
        got = check_value(s, tuple(v) if isinstance(v, list) else v, strict=True)
        assert got == (tuple(v) if isinstance(v, list) else v), name
        if s.type == 'double':
            assert math.isfinite(s.min_value) and math.isfinite(s.max_value), name
        if '.' in name and s.group in ('model', 'vehicle', 'axle', 'identify', 'advice', 'map'):
            assert name.split('.', 1)[0] in ({'soil', 'tyre', 'model'} if s.group == 'model'
                                              else {s.group}), name
        if s.default is None:
            assert s.type in ('double', 'string_array') and s.group == 'axle', name


def test_live_node_parameters_are_the_specs_live_ones():
    """The five the core applies live (the list that was written by hand), from the spec."""
    assert set(LIVE_NODE_PARAMETERS) == {'rolling_radius_m', 'sync_tolerance_s',
                                         'smoothing_window', 'stale_timeout_s',
                                         'interpolation_span_s'}
    from tire_traction.estimator.core import LIVE_NODE_PARAMETERS as core_live
    assert core_live is LIVE_NODE_PARAMETERS
    assert NODE_PARAMETERS['qos_depth'].read_only is True
    assert NODE_PARAMETERS['rolling_radius_m'].read_only is False
    assert [s.py_type for s in (NODE_PARAMETERS['qos_depth'], NODE_PARAMETERS['frame_id'],
                                NODE_PARAMETERS['log_enabled'], PARAMETERS['soil.k'],
                                IDENTIFY_PARAMETERS['identify.parameters'])] == \
        [int, str, bool, float, tuple]


def test_config_has_one_spec_class():
    """No other parameter-spec shape in config/: no class besides ParamSpec whose name ends
    in Spec, no tuple table read by position."""
    classes = []
    for p in sorted((REPO / 'tire_traction' / 'config').glob('*.py')):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ClassDef) and node.name.endswith('Spec'):
                classes.append(f'{p.name}:{node.name}')
    assert classes == ['spec.py:ParamSpec']


def test_params_command_lists_every_parameter(capsys):
    from tire_traction.cli import params
    from tire_traction.config.catalog import markdown_tables
    assert params.main([]) == 0
    out = capsys.readouterr().out
    names = [ln.split()[0] for ln in out.splitlines() if ln and not ln.startswith(' ')]
    assert names == list(ALL_PARAMETERS)
    line = next(ln for ln in out.splitlines() if ln.startswith('smoothing_window '))
    assert line.split() == ['smoothing_window', 'integer', '1', '[1,', '10000]']
    line = next(ln for ln in out.splitlines() if ln.startswith('qos_depth '))
    assert line.split() == ['qos_depth', 'integer', '5', '[msgs]', '[1,', '5000]', '(restart)']
    assert params.main(['--group', 'advice']) == 0
    out = capsys.readouterr().out
    names = [ln.split()[0] for ln in out.splitlines() if ln and not ln.startswith(' ')]
    assert names == [n for n in ALL_PARAMETERS if n.startswith('advice.')] and names
    assert params.main(['--markdown']) == 0
    assert capsys.readouterr().out == markdown_tables()


def test_markdown_rows_carry_the_spec():
    """One row per parameter, its cells the spec's (type, default, unit, range, change)."""
    from tire_traction.config.catalog import markdown_tables
    rows = {}
    for ln in markdown_tables().splitlines():
        cells = [c.strip() for c in ln.replace('\\|', '\x00').split('|')[1:-1]]
        if cells and cells[0].startswith('`'):
            rows[cells[0].strip('`')] = cells
    assert list(rows) == list(ALL_PARAMETERS)
    assert rows['rolling_radius_m'][1:6] == ['double', '`0.79`', 'm', '[0.001, 10]', 'live']
    assert rows['vehicle.kind'][1:6] == ['string', "`'single_wheel'`", '',
                                         "one of 'single_wheel', 'tractor'", 'restart']
    assert rows['axle.front.rolling_radius_m'][2] == 'unset (= `rolling_radius_m`)'
    assert rows['identify.parameters'][1:3] == ['string_array', '`[]`']
    for name, s in ALL_PARAMETERS.items():
        assert rows[name][1] == s.type and rows[name][5] == ('live' if s.live else 'restart')


def test_docs_identification_md_table_is_the_specs():
    """docs/identification.md §2 tables identify.* / advice.* by hand: each row's default,
    unit and range are the spec's (a changed default or range fails here)."""
    rows = {}
    for ln in (REPO / 'docs' / 'identification.md').read_text().splitlines():
        cells = [c.strip() for c in ln.split('|')[1:-1]]
        if len(cells) == 5 and cells[0].startswith('`') and cells[0].strip('`') in \
                IDENTIFY_PARAMETERS:
            rows[cells[0].strip('`')] = cells[1:4]
    want = [n for n, s in IDENTIFY_PARAMETERS.items() if s.group in ('identify', 'advice')]
    assert sorted(rows) == sorted(want)
    for name, (default, unit, rng) in rows.items():
        s = IDENTIFY_PARAMETERS[name]
        if s.type == 'bool':
            assert default == ('true' if s.default else 'false'), name
        elif s.type == 'string_array':
            assert default == '`[]`' and s.default_value() == [], name
        else:
            assert float(default.replace(' ', '')) == s.default, name
            assert unit.replace('–', '-').split(' ')[0] == s.unit, name
            lo, hi = (float(x.replace(' ', '').replace('\u202f', '')) for x in rng.split('–'))
            assert (lo, hi, s.min_inclusive, s.max_inclusive) == (s.min_value, s.max_value,
                                                                  True, True), name
