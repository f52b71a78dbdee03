"""The vehicle parameters (tire_traction.config.vehicle): names, defaults, validation naming
the parameter, the unset axle tyre inheriting tyre.*, tyre.load_kn not used by the tractor,
the params files (config/mfwd_tractor.yaml), the YAML the calibration writes."""
import math
from pathlib import Path

import pytest

from tire_traction.config import (VEHICLE_PARAMETERS, build_tractor, defaults,
                                  model_parameters_from_file, to_vehicle, validate_vehicle,
                                  vehicle_defaults, vehicle_parameters_from_file)
from tire_traction.config.vehicle import TYRE_FIELDS, axle_parameters, vehicle_yaml_lines
from tire_traction.errors import ParameterError

REPO = Path(__file__).resolve().parents[2]
MFWD = REPO / 'config' / 'mfwd_tractor.yaml'


def test_names_and_defaults():
    d = vehicle_defaults()
    assert d['vehicle.kind'] == 'single_wheel'
    assert d['axle.rear.driven'] is True and d['axle.front.driven'] is False
    assert d['axle.front.wheels'] == 2 and d['axle.rear.wheels'] == 2
    for axle in ('front', 'rear'):
        assert d[f'axle.{axle}.joints'] is None
        assert d[f'axle.{axle}.rolling_radius_m'] is None
        for f in TYRE_FIELDS:
            assert d[f'axle.{axle}.tyre.{f}'] is None          # unset: tyre.<f>
            assert VEHICLE_PARAMETERS[f'axle.{axle}.tyre.{f}'].inherits == f'tyre.{f}'
    assert 'load_kn' not in TYRE_FIELDS
    assert VEHICLE_PARAMETERS['vehicle.kind'].read_only
    assert VEHICLE_PARAMETERS['axle.rear.joints'].read_only
    for s in VEHICLE_PARAMETERS.values():
        assert s.description and s.type in ('double', 'integer', 'bool', 'string', 'string_array')


@pytest.mark.parametrize('name,value,match', [
    ('vehicle.kind', 'truck', 'vehicle.kind'),
    ('vehicle.wheelbase_m', 0.0, 'vehicle.wheelbase_m'),
    ('vehicle.hitch_height_m', -0.1, 'vehicle.hitch_height_m'),
    ('axle.front.static_load_kn', float('nan'), 'axle.front.static_load_kn'),
    ('axle.rear.wheels', 0, 'axle.rear.wheels'),
    ('axle.front.wheels', 2.5, 'axle.front.wheels'),
    ('axle.front.driven', 'yes', 'axle.front.driven'),
    ('axle.rear.joints', ['a', 'a'], 'axle.rear.joints'),
    ('axle.front.tyre.deflection_m', 0.0, 'axle.front.tyre.deflection_m'),
    ('axle.front.tyre.volume_stiffness', 1.0, 'axle.front.tyre.volume_stiffness'),
])
def test_errors_name_the_parameter(name, value, match):
    with pytest.raises(ParameterError, match=match) as e:
        validate_vehicle({name: value})
    assert e.value.name == name or 'unknown' in str(e.value)


def test_cross_checks():
    with pytest.raises(ParameterError, match='axle.rear.driven'):
        validate_vehicle({'vehicle.kind': 'tractor', 'axle.rear.driven': False})
    with pytest.raises(ParameterError, match='axle.front.joints'):
        validate_vehicle({'axle.front.joints': ['x'], 'axle.rear.joints': ['x', 'y']})
    assert validate_vehicle({'axle.rear.joints': 'rear_left, rear_right'})[
        'axle.rear.joints'] == ('rear_left', 'rear_right')
    assert validate_vehicle({'axle.front.wheels': 4.0})['axle.front.wheels'] == 4


def test_axle_tyre_inherits_tyre_and_load_comes_from_the_axle():
    p = defaults()
    p['tyre.outer_diameter_m'] = 1.7
    v = {'vehicle.kind': 'tractor', 'axle.front.tyre.outer_diameter_m': 1.2,
         'axle.front.static_load_kn': 20.0, 'axle.front.wheels': 2,
         'axle.rear.static_load_kn': 30.0, 'axle.rear.wheels': 4}
    f = axle_parameters(p, v, 'front')
    r = axle_parameters(p, v, 'rear')
    assert f['tyre.outer_diameter_m'] == 1.2 and r['tyre.outer_diameter_m'] == 1.7
    assert f['tyre.section_width_m'] == p['tyre.section_width_m']        # unset: inherited
    assert f['tyre.load_kn'] == 10.0 and r['tyre.load_kn'] == 7.5       # axle / wheels
    veh, fsi, rsi = to_vehicle(p, v, rolling_radius_m=0.8)
    assert fsi.r0 == 0.6 and rsi.r0 == 0.85 and fsi.load == 10e3 and rsi.load == 7.5e3
    assert veh.front.rolling_radius == 0.8 and veh.rear.wheels == 4
    # tyre.load_kn is not used in tractor mode
    p2 = dict(p, **{'tyre.load_kn': 99.0})
    a, b = build_tractor(p, v), build_tractor(p2, v)
    assert a.predict_one(0.15) == b.predict_one(0.15)
    # an impossible axle tyre names the axle's parameter
    with pytest.raises(ParameterError, match='axle.front.tyre.deflection_m') as e:
        axle_parameters(p, dict(v, **{'axle.front.tyre.deflection_m': 0.5}), 'front')
    assert e.value.name == 'axle.front.tyre.deflection_m'


def test_mfwd_params_file_is_the_synthetic_runs_parameter_set():
    from tire_traction.synth.mfwd import TRUE_MODEL_PARAMETERS, TRUE_VEHICLE_PARAMETERS
    mp = model_parameters_from_file(MFWD)            # vehicle names accepted, left out
    vp = vehicle_parameters_from_file(MFWD)
    assert not set(mp) & set(vp)
    for k, v in TRUE_MODEL_PARAMETERS.items():
        assert mp[k] == v, k
    assert validate_vehicle(vp) == validate_vehicle(TRUE_VEHICLE_PARAMETERS)
    p = defaults()
    p.update(mp)
    for k in p:
        if k != 'tyre.load_kn' and k in mp:
            assert mp[k] == p[k]


def test_unknown_vehicle_name_in_a_file_names_it_and_its_line(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    axle:\n      front:\n        wheel: 2\n')
    with pytest.raises(ParameterError, match=r"line 5: unknown parameter 'axle.front.wheel' "
                                             r"\(did you mean axle.front.wheels\?\)"):
        model_parameters_from_file(f)


def test_yaml_lines_round_trip(tmp_path):
    vp = validate_vehicle(vehicle_parameters_from_file(MFWD))
    f = tmp_path / 'v.yaml'
    f.write_text('/**:\n  ros__parameters:\n' + '\n'.join(vehicle_yaml_lines(vp)) + '\n')
    assert validate_vehicle(vehicle_parameters_from_file(f)) == vp
    # unset stays unset
    assert 'tyre:' in f.read_text() and 'lug_height_m' not in f.read_text()
    assert math.isclose(vp['axle.front.rolling_radius_m'], 0.6)


def _doc_table():
    """docs/tractor.md's parameter table: {name: (type, default text, range text)}."""
    rows = {}
    for line in (REPO / 'docs' / 'tractor.md').read_text().splitlines():
        cells = [c.strip() for c in line.replace('\\|', '\x00').split('|')[1:-1]]
        if len(cells) == 7 and cells[0].startswith('`') and cells[0][1:-1] in VEHICLE_PARAMETERS:
            rows[cells[0][1:-1]] = (cells[1], cells[2].strip('`'),
                                    cells[3].replace('\x00', '|').replace('−', '-'))
    return rows


def _parse_range(text):
    """'(0, 20]' -> (0.0, 20.0, False, True)."""
    lo, hi = text[1:-1].split(',')
    return float(lo), float(hi), text[0] == '[', text[-1] == ']'


def test_every_parameter_is_as_docs_tractor_md_says_and_its_bounds_hold():
    """Each vehicle parameter of docs/tractor.md's table (every one but the axle tyres, which
    are tyre.*'s): the type, the default and the range or choices the docs give are the
    spec's; and validate_vehicle keeps to that range exactly -- each bound accepted when the
    docs include it, refused when they exclude it, a step beyond refused (one line naming
    the parameter)."""
    docs = _doc_table()
    named = {n for n in VEHICLE_PARAMETERS if '.tyre.' not in n}
    assert set(docs) == named, named ^ set(docs)
    d = vehicle_defaults()
    types = {'double': 'double', 'integer': 'integer', 'bool': 'bool', 'string': 'string',
             'string array': 'string_array'}
    checked = 0
    for name, (typ, default, rng) in docs.items():
        spec = VEHICLE_PARAMETERS[name]
        assert spec.type == types[typ], name
        want = {'unset': None, 'true': True, 'false': False}.get(default, default)
        if spec.type == 'double' and want is not None:
            want = float(want)
        elif spec.type == 'integer':
            want = int(want)
        assert d[name] == want and type(d[name]) is type(want), name
        if '|' in rng:
            assert spec.choices == tuple(c.strip() for c in rng.split('|')), name
            for c in spec.choices:
                assert validate_vehicle({name: c})[name] == c
            with pytest.raises(ParameterError, match=name):
                validate_vehicle({name: spec.choices[0].upper()})
            continue
        if not rng:
            continue
        lo, hi, lo_in, hi_in = _parse_range(rng)
        assert (spec.min_value, spec.max_value, spec.min_inclusive, spec.max_inclusive) == (
            lo, hi, lo_in, hi_in), name
        step = 1 if spec.type == 'integer' else 1e-9 * max(1.0, abs(hi))
        for v, ok in ((lo, lo_in), (hi, hi_in), (lo - step, False), (hi + step, False)):
            v = int(v) if spec.type == 'integer' else v
            if ok:
                assert validate_vehicle({name: v})[name] == v, (name, v)
            else:
                with pytest.raises(ParameterError, match=name) as e:
                    validate_vehicle({name: v})
                assert e.value.name == name and '\n' not in str(e.value)
                assert spec.range_text() in str(e.value)
            checked += 1
    assert checked >= 4 * 8
    assert VEHICLE_PARAMETERS['vehicle.wheelbase_m'].range_text() == '(0, 20] m'
    assert VEHICLE_PARAMETERS['vehicle.front_lead'].range_text() == '[-0.5, 0.5] -'
    assert VEHICLE_PARAMETERS['axle.rear.wheels'].range_text() == '[1, 8]'


def test_to_vehicle_carries_every_parameter_to_the_si_description():
    """to_vehicle by hand: kN -> N, each axle's own wheels, driven flag, joints, rolling
    radius (set, or the given default, or 0.79 m), the geometry; the front tyre's own
    section and the rear's inherited one."""
    p = defaults()
    v = {'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.7, 'vehicle.hitch_height_m': 0.6,
         'vehicle.front_lead': -0.03, 'axle.front.static_load_kn': 21.0,
         'axle.front.driven': True, 'axle.front.wheels': 2,
         'axle.front.joints': ['fl', 'fr'], 'axle.front.rolling_radius_m': 0.61,
         'axle.front.tyre.section_width_m': 0.31, 'axle.rear.static_load_kn': 33.0,
         'axle.rear.wheels': 4, 'axle.rear.joints': ['rl', 'rr']}
    veh, fsi, rsi = to_vehicle(p, v)
    assert (veh.wheelbase, veh.hitch_height, veh.front_lead) == (2.7, 0.6, -0.03)
    assert (veh.front.static_load, veh.front.driven, veh.front.wheels, veh.front.joints,
            veh.front.rolling_radius) == (21e3, True, 2, ('fl', 'fr'), 0.61)
    assert (veh.rear.static_load, veh.rear.driven, veh.rear.wheels, veh.rear.joints,
            veh.rear.rolling_radius) == (33e3, True, 4, ('rl', 'rr'), 0.79)
    assert fsi.section_width == 0.31 and rsi.section_width == p['tyre.section_width_m']
    assert (fsi.load, rsi.load) == (10.5e3, 8.25e3)
    assert to_vehicle(p, v, rolling_radius_m=0.8)[0].rear.rolling_radius == 0.8
    assert veh.weight == 54e3 and veh.transfer_ratio == pytest.approx(0.6 / 2.7)
    # a front axle of no wheels: the load of a 'wheel' is the axle's, nothing divides by 0
    _, fsi0, _ = to_vehicle(p, dict(v, **{'axle.front.wheels': 0}))
    assert fsi0.load == 21e3
    # the defaults: a 2WD of 10 + 23.5 kN, L 2.4 m, h 0.45 m
    veh, _, _ = to_vehicle(p, {'vehicle.kind': 'tractor', 'axle.rear.joints': ['r']})
    assert (veh.wheelbase, veh.hitch_height, veh.front_lead, veh.front.static_load,
            veh.rear.static_load, veh.front.driven) == (2.4, 0.45, 0.0, 10e3, 23.5e3, False)
