"""Faults of the command-line tools: malformed or unknown params, existing outputs, bag
metadata that lies (docs/faults.md)."""
import json
from pathlib import Path

import yaml

from tire_traction.cli import model as model_report
from tire_traction.cli import replay

from helpers.bags import run_bag

REPO = Path(__file__).resolve().parents[2]


def _one_error(capsys, prog):
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if 'error:' in x]
    assert len(lines) == 1 and lines[0].startswith(f'tire-traction {prog}: error:'), err
    return lines[0]


def test_model_cli_params_malformed_and_unknown(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    soil:\n      k: 55.0\n     n: 1.3\n')
    assert model_report.main(['--params', str(bad), '--quiet']) == 2
    assert 'line 5' in _one_error(capsys, 'model')
    unk = tmp_path / 'unk.yaml'
    unk.write_text('/**:\n  ros__parameters:\n    soil:\n      kk: 55.0\n')
    assert model_report.main(['--params', str(unk), '--quiet']) == 2
    e = _one_error(capsys, 'model')
    assert "'soil.kk'" in e and 'line 4' in e


def test_cli_params_accept_a_node_params_file(tmp_path, capsys):
    """``replay --params`` and ``model --params`` take the node's params file: its node
    parameters (topics, log_dir, use_sim_time, in '/**' or the node's own section) are known
    names, the model parameters are used; a typo is still refused with its line."""
    bag = run_bag(tmp_path)
    cfg = REPO / 'config' / 'u650_sandy_loam.yaml'
    node = tmp_path / 'node.yaml'
    node.write_text('/**:\n  ros__parameters:\n    use_sim_time: true\n    soil:\n'
                    '      cohesion_kpa: 18.0\n'
                    'tire_traction_estimator:\n  ros__parameters:\n'
                    '    log_dir: /tmp/logs\n    qos_depth: 500\n    log_flush_period_s: 0.2\n')
    for f in (cfg, node):
        out = tmp_path / f'{f.stem}.json'
        assert model_report.main(['--params', str(f), '--quiet', '--json', str(out)]) == 0, \
            capsys.readouterr().err
        got = json.loads(out.read_text())['parameters']
        assert got['soil.cohesion_kpa'] == (18.0 if f is node else 25.0)
        assert 'log_dir' not in got and 'rolling_radius_m' not in got
        assert replay.main([str(bag), '--params', str(f), '--quiet']) == 0, capsys.readouterr().err
    typo = tmp_path / 'typo.yaml'
    typo.write_text('/**:\n  ros__parameters:\n    log_dir: x\n    log_dri: y\n')
    assert model_report.main(['--params', str(typo), '--quiet']) == 2
    e = _one_error(capsys, 'model')
    assert "'log_dri'" in e and 'line 4' in e
    assert replay.main([str(bag), '--params', str(typo), '--quiet']) == 2
    e = _one_error(capsys, 'replay')
    assert "'log_dri'" in e and 'line 4' in e


def test_replay_params_malformed(tmp_path, capsys):
    # unknown names: cli/test_replay.py::test_bad_params_and_options
    bag = run_bag(tmp_path)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    soil.k: {55.0\n')
    assert replay.main([str(bag), '--params', str(bad)]) == 2
    e = _one_error(capsys, 'replay')
    assert 'bad.yaml' in e and 'line' in e


def test_model_cli_never_overwrites(tmp_path, capsys):
    for opt in ('--json', '--csv', '--pressure-csv'):
        out = tmp_path / f'out{opt}'
        out.write_text('keep')
        assert model_report.main([opt, str(out), '--quiet']) == 2
        assert 'exists' in _one_error(capsys, 'model') and out.read_text() == 'keep'
        assert model_report.main([opt, str(out), '--quiet', '--force']) == 0
        assert out.read_text() != 'keep'


def test_replay_metadata_missing_or_lying_scored_with_warning(tmp_path, capsys):
    # the reader side: bagio/test_reader.py::test_bare_mcap_and_metadata_missing,
    # ::test_metadata_lying_about_counts; here the replay tool scores and warns
    lying = run_bag(tmp_path, name='lying')
    meta_path = lying / 'metadata.yaml'
    meta = yaml.safe_load(meta_path.read_text())
    for t in meta['rosbag2_bagfile_information']['topics_with_message_count']:
        t['message_count'] += 1000
    meta_path.write_text(yaml.safe_dump(meta))
    j = tmp_path / 'lying.json'
    assert replay.main([str(lying), '--json', str(j), '--quiet']) == 0
    err = capsys.readouterr().err
    assert 'warning' in err and 'metadata.yaml says' in err
    assert len(json.loads(j.read_text())['points']) == 2

    missing = run_bag(tmp_path, name='missing')
    (missing / 'metadata.yaml').unlink()
    j = tmp_path / 'missing.json'
    assert replay.main([str(missing), '--json', str(j), '--quiet']) == 0
    assert 'metadata.yaml missing' in capsys.readouterr().err
    assert len(json.loads(j.read_text())['points']) == 2


def test_replay_steady_run_with_constant_force_reports_undefined_measures(tmp_path, capsys):
    """A steady run whose windows all read the same force: every standard error is 0, so
    Pw95CI, MSAD and RMSSD are undefined.  Replay scores it (exit 0), prints '—' for them
    with the reason, and the JSON has null plus the reason; r², MAD and RMSD are given."""
    from helpers.bags import JS, TW, WR, write_bag
    from helpers.runs import run_arrays
    a = run_arrays([(30, 2500, 0.1, 1.8), (30, 4000, 0.2, 1.5)], rates=(50, 25, 20),
                   turn_s=15, force_noise=0.0)
    bag = write_bag(tmp_path / 'steady', {
        '/wheel_speed': (JS, list(zip(a['wheel_t'].tolist(), a['wheel_rad_s'].tolist()))),
        '/ground_speed': (TW, list(zip(a['ground_t'].tolist(), a['ground_m_s'].tolist()))),
        '/drawbar_force': (WR, list(zip(a['force_t'].tolist(), a['force_n'].tolist())))})
    out = tmp_path / 'steady.json'
    assert replay.main([str(bag), '--json', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'undefined' in text and 'standard error 0' in text
    m = json.loads(out.read_text())['metrics']['elliptic']
    assert m['msad'] is None and m['rmssd'] is None and m['pw95ci_percent'] is None
    assert 'standard error' in m['undefined']['msad']
    assert m['mad_n'] is not None and m['rmsd_n'] is not None
