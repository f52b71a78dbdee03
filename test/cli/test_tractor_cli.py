"""The command-line tools at the tractor level: ``model --json`` gives ``vehicle_curve``,
``--plot`` the tractor-performance chart; ``replay`` and ``calibrate`` score and fit the
tractor's drawbar pull on the bundled MFWD bag (synthetic, parameters known); ``estimate``
writes the tractor's outputs."""
import json
import math

import pytest
import yaml

from tire_traction.cli import calibrate, estimate, model, replay
from tire_traction.config import (model_parameters_from_file, validate_vehicle,
                                  vehicle_parameters_from_file)
from tire_traction.resources import bag_path, config_path

BAG = bag_path('mfwd_tractor')
CFG = config_path('mfwd_tractor.yaml')
ROW = {'slip', 'front_slip', 'drawbar_pull_n', 'tractive_efficiency', 'front_load_n',
       'rear_load_n', 'front_net_traction_n', 'front_gross_traction_n',
       'front_motion_resistance_n', 'rear_net_traction_n', 'rear_gross_traction_n',
       'rear_motion_resistance_n'}


def test_model_json_has_the_vehicle_curve(tmp_path, capsys):
    out, png = tmp_path / 'm.json', tmp_path / 'm.png'
    assert model.main(['--params', str(CFG), '--json', str(out), '--plot', str(png),
                       '--slip-step', '0.05']) == 0
    text = capsys.readouterr().out
    assert 'tyre.load_kn is NOT used here' in text and 'Tractor sweep' in text
    doc = json.loads(out.read_text())
    assert set(doc['models']) == {'constant', 'elliptic'}         # the per-wheel ones stay
    curve = doc['vehicle_curve']
    assert len(curve) == 11 and set(curve[0]) == ROW
    assert [r['slip'] for r in curve] == pytest.approx([i * 0.05 for i in range(11)])
    for r in curve:       # weight transfer: the weight is kept, the rear gains what P h/L says
        assert r['front_load_n'] + r['rear_load_n'] == pytest.approx(44e3)
        assert r['rear_load_n'] - 26e3 == pytest.approx(r['drawbar_pull_n'] * 0.45 / 2.5,
                                                        abs=1e-4)
        assert r['front_net_traction_n'] + r['rear_net_traction_n'] == \
            pytest.approx(r['drawbar_pull_n'])
        assert r['front_slip'] == pytest.approx(1 - (1 - r['slip']) / 1.02)
    assert max(r['tractive_efficiency'] for r in curve) == pytest.approx(0.65, abs=0.02)
    assert doc['vehicle']['tyre_load_kn_used'] is False
    assert doc['vehicle']['load_table']['rear']['net_n'] < 0.4
    assert png.stat().st_size > 10_000


def test_model_single_wheel_json_has_no_vehicle_curve(tmp_path):
    out = tmp_path / 'm.json'
    assert model.main(['--json', str(out), '--quiet']) == 0
    assert 'vehicle_curve' not in json.loads(out.read_text())
    out2 = tmp_path / 'm2.json'       # --set switches to the tractor too
    assert model.main(['--json', str(out2), '--quiet', '--set', 'vehicle.kind=tractor',
                       '--set', 'axle.front.driven=true', '--set', 'model.kind=brixius']) == 0
    doc = json.loads(out2.read_text())
    assert doc['vehicle']['model'] == 'brixius' and len(doc['vehicle_curve']) == 51


def test_replay_scores_the_tractor_on_the_mfwd_bag(tmp_path, capsys):
    out = tmp_path / 'r.json'
    assert replay.main([str(BAG), '--params', str(CFG), '--models', 'all', '--json',
                        str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith('TRACTOR LEVEL (vehicle.kind: tractor')
    doc = json.loads(out.read_text())
    assert doc['level'] == 'tractor'
    assert doc['options']['joints'] == ['rear_left', 'rear_right']
    assert doc['options']['rolling_radius_m'] == 0.79
    assert doc['vehicle']['power_joints'] == ['rear_left', 'rear_right', 'front_left',
                                              'front_right']
    assert len(doc['points']) == 8
    m = doc['metrics']
    # the bag was made from the elliptic tractor: it fits to the noise, the baselines don't
    assert m['elliptic']['r2'] > 0.99 and m['elliptic']['mad_n'] < 300.0
    assert m['elliptic']['pw95ci_percent'] >= 75.0
    assert m['brixius']['mad_n'] > 10 * m['elliptic']['mad_n']
    eff = doc['efficiency']['metrics']['elliptic']
    assert eff['mad'] < 0.03                    # TE vs F v / sum(T omega) of all 4 wheels
    for p in doc['points']:
        assert p['predicted_net_traction_n']['elliptic'] == pytest.approx(
            p['measured_net_traction_n'], abs=4 * p['standard_error_n'] + 100.0)


def test_replay_without_params_is_the_single_wheel_level(tmp_path, capsys):
    """The same bag, no params: the paper's single wheel (every joint would have to agree:
    here the rear joints are chosen)."""
    out = tmp_path / 'r.json'
    assert replay.main([str(BAG), '--joint', 'rear_left,rear_right', '--json', str(out),
                        '--quiet']) == 0
    doc = json.loads(out.read_text())
    assert doc['level'] == 'single_wheel' and 'vehicle' not in doc


def test_calibrate_the_tractor_recovers_the_soil(tmp_path, capsys):
    """Start from the paper's c = 25 kPa, K = 0.05 m: the tractor-level fit finds the
    synthetic run's 20 kPa and 0.04 m within its 95 % intervals; the YAML it writes has the
    vehicle too and runs the tractor again."""
    cfg = yaml.safe_load(CFG.read_text())
    cfg['/**']['ros__parameters']['soil']['cohesion_kpa'] = 25.0
    cfg['/**']['ros__parameters']['soil']['shear_modulus_m'] = 0.05
    start = tmp_path / 'start.yaml'
    start.write_text(yaml.safe_dump(cfg))
    out = tmp_path / 'fit.yaml'
    assert calibrate.main([str(BAG), '--params', str(start), '--out', str(out),
                           '--no-cv']) == 0
    text = capsys.readouterr().out
    assert 'TRACTOR LEVEL' in text and 'well-posed' in text
    mp = model_parameters_from_file(out)
    vp = validate_vehicle(vehicle_parameters_from_file(out))
    assert vp == validate_vehicle(vehicle_parameters_from_file(CFG))
    assert mp['soil.cohesion_kpa'] == pytest.approx(20.0, abs=1.5)
    assert mp['soil.shear_modulus_m'] == pytest.approx(0.04, abs=0.002)
    body = out.read_text()
    assert 'tractor level' in body
    ci = [line for line in body.splitlines() if 'cohesion_kpa:' in line][0]
    lo, hi = (float(x) for x in ci.split('CI [')[1].rstrip(']').split(', '))
    assert lo <= 20.0 <= hi


def test_estimate_writes_the_tractor_outputs(tmp_path, capsys):
    out = tmp_path / 'est'
    assert estimate.main([str(BAG), '--params', str(CFG), '--out', str(out)]) == 0
    text = capsys.readouterr().out
    n = {}
    for line in text.splitlines():
        if line.strip().startswith('out '):
            topic, count = line.strip()[4:].rsplit(': ', 1)
            n[topic] = int(count)
    ns = '/tire_traction_estimator/'
    for k in ('predicted_drawbar_pull', 'predicted_tractive_efficiency',
              'measured_tractive_efficiency', 'axle/front/slip', 'axle/rear/slip',
              'axle/front/predicted_net_traction', 'axle/rear/predicted_net_traction'):
        assert n[ns + k] > 7000, k            # ~20 Hz ground speed, 388 s
    assert n[ns + 'predicted_drawbar_pull'] == n[ns + 'slip']
    assert n[ns + 'measured_efficiency'] == 0          # single-wheel only
    assert math.isfinite(n[ns + 'slip'])


def test_replay_without_front_joints_measures_no_tractive_efficiency(tmp_path, capsys):
    """A driven front axle whose joints are not given: its input power is unknown, so no
    tractive efficiency is 'measured' from the rear torques alone."""
    p = tmp_path / 'p.yaml'
    p.write_text('/**:\n  ros__parameters:\n'
                 '    vehicle: {kind: tractor, wheelbase_m: 2.5, hitch_height_m: 0.45}\n'
                 '    axle:\n'
                 '      front: {static_load_kn: 18.0, driven: true}\n'
                 '      rear: {static_load_kn: 26.0, joints: [rear_left, rear_right]}\n')
    out = tmp_path / 'r.json'
    assert replay.main([str(BAG), '--params', str(p), '--json', str(out), '--quiet']) == 0
    assert 'no measured tractive efficiency' in capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert 'efficiency' not in doc and doc['level'] == 'tractor'
