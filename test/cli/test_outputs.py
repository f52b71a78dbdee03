"""Outputs, interrupts and numeric options of the command-line tools (docs/faults.md,
"Outputs, options and interrupts"): no call destroys what was there, every refusal is one
line and exit 2, a stopped call exits 130 / 143 and leaves no partial or temporary output.

Every bag used is a copy in tmp_path (the bundled bags are never touched); "intact" is
checked with SHA-256 of every file before and after."""
import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tire_traction.cli import calibrate, demo, estimate, make_bag, model, replay
from tire_traction.resources import bag_path

from helpers.bags import run_bag

PLOWING = bag_path('plowing_u650')
MFWD = bag_path('mfwd_tractor')


def digest(path) -> dict:
    """{relative path: sha256} of a file or of every file under a directory."""
    p = Path(path)
    files = [p] if p.is_file() else sorted(x for x in p.rglob('*') if x.is_file())
    return {str(f.relative_to(p) if p.is_dir() else f.name):
            hashlib.sha256(f.read_bytes()).hexdigest() for f in files}


def leftovers(d) -> list:
    """Temporary names the output rule would leave in ``d`` (``.NAME.tmp-*``)."""
    return sorted(x.name for x in Path(d).iterdir() if '.tmp-' in x.name)


def one_error(capsys, prog) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f'{prog}: error:'), err
    return err[0]


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Copies of the bundled bags and a small field run (module-wide: read only)."""
    d = tmp_path_factory.mktemp('bags')
    shutil.copytree(PLOWING, d / 'plowing')
    shutil.copytree(MFWD, d / 'mfwd')
    run_bag(d, name='small')
    shutil.copy(d / 'small' / 'small.mcap', d / 'small.mcap')
    return d


@pytest.fixture
def prev(tmp_path):
    """An existing estimate log (a real one) and its digest."""
    out = tmp_path / 'prev'
    out.mkdir()
    (out / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    (out / 'prev_0.mcap').write_bytes(os.urandom(4096))
    return out, digest(out)


# ----------------------------------------------------------------------------- data loss
def test_estimate_out_is_the_bag_refused_and_the_bag_intact(bags, tmp_path, capsys):
    bag = tmp_path / 'bag'
    shutil.copytree(bags / 'small', bag)
    before = digest(bag)
    for out in (bag, bag / 'inside', tmp_path):           # the bag, inside it, around it
        assert estimate.main([str(bag), '--out', str(out), '--force', '--quiet']) == 2
        e = one_error(capsys, 'tire-traction estimate')
        assert '--out' in e and 'BAG' in e
    assert digest(bag) == before


def test_estimate_failing_inputs_leave_an_existing_out_intact(bags, tmp_path, prev, capsys):
    out, before = prev
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    soil:\n      k: -5.0\n')
    for argv in ([str(tmp_path / 'nope')], [str(bags / 'small'), '--params', str(bad)],
                 [str(bags / 'mfwd')]):               # the last fails after the whole run
        assert estimate.main([*argv, '--out', str(out), '--force', '--quiet']) == 2
        one_error(capsys, 'tire-traction estimate')
        assert digest(out) == before and leftovers(tmp_path) == []


def test_estimate_force_replaces_only_when_complete(bags, tmp_path, prev, capsys):
    out, before = prev
    assert estimate.main([str(bags / 'small'), '--out', str(out), '--force', '--quiet']) == 0
    after = digest(out)
    assert after != before and 'out_0.mcap' not in after and leftovers(tmp_path) == []
    assert sorted(after) == ['metadata.yaml', 'prev_0.mcap']    # named after the directory
    # a directory that is not a bag is never replaced, not even with --force
    home = tmp_path / 'home'
    home.mkdir()
    (home / 'notes.txt').write_text('keep')
    assert estimate.main([str(bags / 'small'), '--out', str(home), '--force']) == 2
    assert 'not a rosbag2 bag' in one_error(capsys, 'tire-traction estimate')
    assert (home / 'notes.txt').read_text() == 'keep'


def test_make_bag_bad_rate_leaves_out_intact(tmp_path, prev, capsys):
    out, before = prev
    assert make_bag.main([str(out), '--force', '--rate', '5']) == 2
    assert '--rate' in one_error(capsys, 'tire-traction make-bag')
    assert digest(out) == before and leftovers(tmp_path) == []


def test_replay_json_onto_the_recording_refused(bags, tmp_path, capsys):
    x = tmp_path / 'X.mcap'
    shutil.copy(bags / 'small.mcap', x)
    before = digest(x)
    os.link(x, tmp_path / 'hard.mcap')                       # the same file, another name
    for out in (x, tmp_path / 'hard.mcap', tmp_path / '.' / 'X.mcap'):
        assert replay.main([str(x), '--json', str(out), '--force', '--quiet']) == 2
        e = one_error(capsys, 'tire-traction replay')
        assert '--json' in e and 'BAG' in e
    assert digest(x) == before


def test_outputs_that_are_the_params_file_or_each_other_refused(bags, tmp_path, capsys):
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters:\n    soil:\n      k: 55.0\n')
    before = digest(params)
    assert model.main(['--params', str(params), '--json', str(params), '--force',
                       '--quiet']) == 2
    assert '--json' in (e := one_error(capsys, 'tire-traction model')) and '--params' in e
    assert calibrate.main([str(bags / 'small'), '--params', str(params), '--out', str(params),
                           '--force']) == 2
    assert '--out' in (e := one_error(capsys, 'tire-traction calibrate')) and '--params' in e
    assert digest(params) == before
    a = tmp_path / 'A'
    a.write_text('keep')
    for argv in (['--json', str(a), '--csv', str(a)],
                 ['--json', str(a), '--pressure-csv', str(tmp_path / '.' / 'A')]):
        assert model.main([*argv, '--force', '--quiet']) == 2
        e = one_error(capsys, 'tire-traction model')
        assert '--json and --' in e and 'different files' in e
    assert a.read_text() == 'keep'
    assert replay.main([str(bags / 'small'), '--json', str(a), '--plot', str(a),
                        '--force', '--quiet']) == 2
    assert '--json and --plot' in one_error(capsys, 'tire-traction replay')
    # an output inside the input bag directory
    assert calibrate.main([str(bags / 'small'), '--online', '--json',
                           str(bags / 'small' / 'x.json')]) == 2
    assert 'inside the input BAG' in one_error(capsys, 'tire-traction calibrate')
    assert not (bags / 'small' / 'x.json').exists()


def test_a_failing_call_leaves_no_output_and_no_temporary(bags, tmp_path, capsys):
    """replay / calibrate fail after their outputs were reserved: nothing is left."""
    j = tmp_path / 'r.json'
    j.write_text('old')
    assert replay.main([str(bags / 'small'), '--json', str(j), '--force', '--quiet',
                        '--force-threshold', '1e7']) == 2       # no pass
    one_error(capsys, 'tire-traction replay')
    assert j.read_text() == 'old' and leftovers(tmp_path) == []
    y = tmp_path / 'fit.yaml'
    assert calibrate.main([str(bags / 'small'), '--out', str(y), '--fit', 'soil.bogus']) == 2
    assert not y.exists() and leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- unwritable
@pytest.mark.parametrize('prog, argv', [
    ('model', ['--quiet', '--json', '{o}']),
    ('model', ['--quiet', '--plot', '{o}']),
    ('replay', ['{small}', '--quiet', '--csv', '{o}']),
    ('calibrate', ['{small}', '--no-cv', '--out', '{o}']),
    ('calibrate', ['{small}', '--online', '--json', '{o}']),
    ('estimate', ['{small}', '--quiet', '--out', '{o}']),
    ('make-bag', ['{o}']),
])
@pytest.mark.parametrize('where', ['missing_dir', 'proc', 'read_only'])
def test_unwritable_place_one_line_exit_2(bags, tmp_path, capsys, prog, argv, where):
    if where == 'read_only':
        if os.geteuid() == 0:
            pytest.skip('root writes into a mode-555 directory')
        d = tmp_path / 'ro'
        d.mkdir()
        d.chmod(0o555)
        o = d / 'x.png'
    else:
        o = (tmp_path / 'no' / 'such' / 'x.png') if where == 'missing_dir' else \
            Path('/proc/tire_traction_x.png')
    mains = {'model': model.main, 'replay': replay.main, 'calibrate': calibrate.main,
             'estimate': estimate.main, 'make-bag': make_bag.main}
    args = [a.format(o=o, small=bags / 'small') for a in argv]
    t0 = time.perf_counter()
    assert mains[prog](args) == 2
    e = one_error(capsys, f'tire-traction {prog}')
    assert str(o) in e
    assert time.perf_counter() - t0 < 5          # refused before computing (make-bag: ~10 s)


def test_dev_full_is_exit_2(bags, capsys):
    """ENOSPC on write or on close: exit 2, one line (it was exit 0 having written nothing)."""
    for argv in (['--json', '/dev/full'], ['--plot', '/dev/full', '--force'],
                 ['--csv', '/dev/full']):
        assert model.main([*argv, '--quiet']) == 2
        e = one_error(capsys, 'tire-traction model')
        assert '/dev/full' in e and 'No space left' in e
    assert replay.main([str(bags / 'small'), '--json', '/dev/full', '--quiet']) == 2
    assert 'No space left' in one_error(capsys, 'tire-traction replay')
    # a character device is written in place: /dev/null takes it, nothing replaced
    assert model.main(['--json', '/dev/null', '--quiet']) == 0
    assert Path('/dev/null').is_char_device()


def test_estimate_disk_full_on_the_log_is_exit_2(bags, tmp_path, capsys, monkeypatch):
    """The log's writer fails (ENOSPC) mid-run: exit 2 naming --out, nothing in place."""
    from tire_traction.bagio.writer import BagWriter

    from helpers.disk import Disk
    disk = Disk()
    disk.full = True
    monkeypatch.setattr(BagWriter, 'default_opener', disk)
    out = tmp_path / 'log'
    assert estimate.main([str(bags / 'small'), '--out', str(out), '--quiet']) == 2
    e = one_error(capsys, 'tire-traction estimate')
    assert f'--out {out}' in e and 'cannot write the log' in e
    assert not out.exists() and leftovers(tmp_path) == []
    assert disk.opened and errno.ENOSPC


def test_a_directory_where_a_file_goes_and_a_symlink_refused(bags, tmp_path, capsys):
    d = tmp_path / 'dir'
    d.mkdir()
    (d / 'keep').write_text('keep')
    assert model.main(['--json', str(d), '--force', '--quiet']) == 2
    assert 'is a directory' in one_error(capsys, 'tire-traction model')
    assert (d / 'keep').read_text() == 'keep'
    f = tmp_path / 'file'
    f.write_text('keep')
    assert estimate.main([str(bags / 'small'), '--out', str(f), '--force']) == 2
    assert 'is a file' in one_error(capsys, 'tire-traction estimate')
    assert f.read_text() == 'keep'
    # a symlinked --out: refused (replacing it atomically would replace the link)
    bag = tmp_path / 'bag'
    shutil.copytree(bags / 'small', bag)
    before = digest(bag)
    (tmp_path / 'link').symlink_to(bag)
    (tmp_path / 'dangling').symlink_to(tmp_path / 'nothing')
    for link in ('link', 'dangling'):
        assert estimate.main([str(bags / 'small'), '--out', str(tmp_path / link),
                              '--force']) == 2
        assert 'symbolic link' in one_error(capsys, 'tire-traction estimate')
    assert replay.main([str(bags / 'small'), '--json', str(tmp_path / 'link'),
                        '--force']) == 2
    assert 'symbolic link' in one_error(capsys, 'tire-traction replay')
    assert digest(bag) == before and (tmp_path / 'link').is_symlink()
    assert not (tmp_path / 'nothing').exists()


@pytest.mark.parametrize('prog', ['model', 'replay', 'calibrate'])
def test_unsupported_plot_format_refused_before_computing(bags, tmp_path, capsys, prog):
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.figure import Figure
    assert 'xyz' not in Figure().canvas.get_supported_filetypes()
    o = tmp_path / 'fig.xyz'
    argv = {'model': (model.main, ['--plot', str(o)]),
            'replay': (replay.main, [str(bags / 'small'), '--plot', str(o)]),
            'calibrate': (calibrate.main, [str(bags / 'small'), '--online', '--plot',
                                           str(o)])}[prog]
    assert argv[0](argv[1]) == 2
    cap = capsys.readouterr()
    assert cap.out == ''                            # no report: nothing was computed
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "unsupported plot format '.xyz'" in err[0] and 'png' in err[0]
    assert not o.exists() and leftovers(tmp_path) == []


def test_plot_written_in_the_format_of_its_extension(tmp_path):
    for ext, magic in (('png', b'\x89PNG'), ('pdf', b'%PDF'), ('svg', b'<?xml')):
        o = tmp_path / f'f.{ext}'
        assert model.main(['--plot', str(o), '--quiet']) == 0
        assert o.read_bytes().startswith(magic)
    assert leftovers(tmp_path) == []


def test_demo_bad_bag_leaves_no_directory(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv in (['--bag', 'nope'], ['--bag', 'nope', '--out', 'run1'],
                 ['--params', 'nope.yaml', '--out', 'run1']):
        assert demo.main(argv) == 2
        assert 'nope' in one_error(capsys, 'demo')
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- interrupts
def _start(argv, cwd):
    return subprocess.Popen([sys.executable, '-m', 'tire_traction.cli', *argv], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _wait_for_temporary(proc, d, timeout=60.0):
    """Until the command has reserved its temporary output (it is computing) [bounded]."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if leftovers(d):
            return
        time.sleep(0.01)
    raise AssertionError(f'no temporary output in {d} (exit {proc.poll()})')


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_estimate_keeps_the_old_output(bags, tmp_path, prev, sig, code):
    out, before = prev
    p = _start(['estimate', str(bags / 'plowing'), '--out', str(out), '--force'], tmp_path)
    _wait_for_temporary(p, tmp_path)      # inside the 4 s of the run (the log reserved)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    lines = err.strip().splitlines()
    assert lines == [f'tire-traction estimate: interrupted ({signal.Signals(sig).name}): '
                     'nothing written (earlier outputs kept)'], err
    assert digest(out) == before and leftovers(tmp_path) == []


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_model_keeps_the_old_outputs(tmp_path, sig, code):
    j, c = tmp_path / 'm.json', tmp_path / 'm.csv'
    j.write_text('old json')
    c.write_text('old csv')
    p = _start(['model', '--slip-step', '1e-5', '--slip-max', '1', '--quiet', '--json',
                str(j), '--csv', str(c), '--force'], tmp_path)
    _wait_for_temporary(p, tmp_path)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == code and 'Traceback' not in err, err
    assert len(err.strip().splitlines()) == 1
    assert j.read_text() == 'old json' and c.read_text() == 'old csv'
    assert leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- options
@pytest.mark.parametrize('prog, argv, option', [
    ('replay', ['{small}', '--trim', '1e308'], '--trim'),
    ('replay', ['{small}', '--trim', 'nan'], '--trim'),
    ('replay', ['{small}', '--force-threshold', 'nan'], '--force-threshold'),
    ('replay', ['{small}', '--force-threshold', 'inf'], '--force-threshold'),
    ('replay', ['{small}', '--min-speed', '-1'], '--min-speed'),
    ('replay', ['{small}', '--rolling-radius', '0'], '--rolling-radius'),
    ('replay', ['{small}', '--rolling-radius', 'nan'], '--rolling-radius'),
    ('replay', ['{small}', '--windows', '1'], '--windows'),
    ('replay', ['{small}', '--windows', '2.5'], '--windows'),
    ('calibrate', ['{small}', '--min-speed', '1e308'], '--min-speed'),
    ('calibrate', ['{small}', '--online', '--window', 'nan'], '--window'),
    ('model', ['--slip-step', '1e-12'], '--slip-step'),
    ('model', ['--slip-step', 'nan'], '--slip-step'),
    ('model', ['--slip-max', '2'], '--slip-max'),
    ('make-bag', ['{o}', '--rate', 'nan'], '--rate'),
    ('make-bag', ['{o}', '--rate', '1e9'], '--rate'),
    ('make-bag', ['{o}', '--seed', '-1'], '--seed'),
    ('make-bag', ['{o}', '--seed', '1.5'], '--seed'),
    ('demo', ['--rate', '0', '--out', '{o}'], '--rate'),
    ('demo', ['--timeout', '-1', '--out', '{o}'], '--timeout'),
])
def test_extreme_numeric_options_one_line_exit_2(bags, tmp_path, capsys, prog, argv, option):
    mains = {'model': model.main, 'replay': replay.main, 'calibrate': calibrate.main,
             'make-bag': make_bag.main, 'demo': demo.main}
    o = tmp_path / 'o'
    t0 = time.perf_counter()
    assert mains[prog]([a.format(o=o, small=bags / 'small') for a in argv]) == 2
    assert time.perf_counter() - t0 < 5
    e = one_error(capsys, 'demo' if prog == 'demo' else f'tire-traction {prog}')
    assert option in e and 'Error' not in e
    assert not o.exists()


def test_sweep_size_bounded_with_its_limit_in_the_message(capsys):
    assert model.main(['--slip-step', '1e-6', '--slip-max', '1', '--quiet']) == 2
    e = one_error(capsys, 'tire-traction model')
    assert f'{model.MAX_SWEEP_POINTS}' in e and '1000001' in e


def test_help_states_the_ranges(capsys):
    for main, words in ((replay.main, ['[0.001, 10] m', '[2, 10000]', '[0, 1e+07] N',
                                       '[0, 100] m/s', '[0, 86400]']),
                        (model.main, ['(0, 1]', '100001 points']),
                        (make_bag.main, ['[20, 1000] Hz', '[0, 4.29497e+09]']),
                        (calibrate.main, ['[60, 604800] s'])):
        try:
            assert main(['--help']) == 0
        except SystemExit as exc:
            assert exc.code == 0
        text = ' '.join(capsys.readouterr().out.split())
        for w in words:
            assert w in text, (main.__module__, w)


# ----------------------------------------------------------------------------- estimate
def test_estimate_exits_2_with_the_reason_replay_gives(bags, tmp_path, capsys):
    """A tractor run without its tractor params (the four joints disagree) and a joint
    that is in no message: every wheel message unusable.  Replay and estimate exit 2 with
    the same reason; estimate writes nothing."""
    joint = tmp_path / 'joint.yaml'
    joint.write_text('/**:\n  ros__parameters:\n    wheel_joint: no_such_joint\n')
    for bag, est_extra, rep_extra in ((bags / 'mfwd', [], []),
                                      (bags / 'small', ['--params', str(joint)],
                                       ['--joint', 'no_such_joint'])):
        assert replay.main([str(bag), '--quiet', *rep_extra]) == 2
        r = capsys.readouterr().err.strip().splitlines()[-1]
        out = tmp_path / 'est'
        assert estimate.main([str(bag), '--out', str(out), '--quiet', *est_extra]) == 2
        e = capsys.readouterr().err.strip().splitlines()[-1]
        why = r.split('error: ', 1)[1].split(', e.g. ')
        assert 'has no usable messages' in why[0]
        assert why[0] in e and why[1][:40] in e, (r, e)
        assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize('radius', ['0.0', '.nan', '-0.5'])
def test_estimate_zero_or_nan_rolling_radius_exit_2(bags, tmp_path, capsys, radius):
    """The node's refusal of the file (rolling_radius_m's range [0.001, 10] m, finite), with
    the file and line; replay says the same of the same file (it said the segmentation's
    reason, without the file, until every --params reader took the node's check)."""
    from tire_traction.config import NODE_PARAMETERS
    p = tmp_path / 'r.yaml'
    p.write_text(f'/**:\n  ros__parameters:\n    rolling_radius_m: {radius}\n')
    out = tmp_path / 'est'
    assert estimate.main([str(bags / 'small'), '--params', str(p), '--out', str(out)]) == 2
    e = one_error(capsys, 'tire-traction estimate')
    spec = NODE_PARAMETERS['rolling_radius_m']
    shown = {'0.0': '0', '.nan': 'nan', '-0.5': '-0.5'}[radius]
    assert f'parameter rolling_radius_m = {shown} ' in e, e
    assert f'[{spec.min_value:g}, {spec.max_value:g}] m' in e and f'(params file {p} line 3)' in e
    assert replay.main([str(bags / 'small'), '--params', str(p), '--quiet']) == 2
    r = one_error(capsys, 'tire-traction replay')
    assert r.split('error: ', 1)[1] == e.split('error: ', 1)[1]
    assert not out.exists()


def test_estimate_success_output_complete_and_json_free_of_temporaries(bags, tmp_path):
    """Also: the small run's one message logged 54 years after the others (a log-time jump)
    gives a bounded number of /diagnostics (it gave one per second of the gap: no end)."""
    from tire_traction.bagio import open_bag
    out = tmp_path / 'est'
    p = subprocess.run([sys.executable, '-m', 'tire_traction.cli', 'estimate',
                        str(bags / 'small'), '--out', str(out), '--quiet'], timeout=120)
    assert p.returncode == 0
    with open_bag(out) as b:
        assert 0 < b.topics['/diagnostics'].count < 200
    meta = (out / 'metadata.yaml').read_text()
    assert '.tmp-' not in meta and 'est_0.mcap' in meta
    assert leftovers(tmp_path) == []
    j = tmp_path / 's.json'
    assert replay.main([str(out), '--json', str(j), '--quiet']) == 0
    assert json.loads(j.read_text())['bag']['path'] == str(out)


def test_a_signal_whose_exception_was_lost_still_stops_the_commit(tmp_path, capsys):
    """A signal handler's exception can be lost (CPython swallows one raised while it
    compiles a module): the signal is remembered, commit refuses, the command exits 143."""
    from tire_traction.cli import common
    o = tmp_path / 'o.json'
    o.write_text('old')

    @common.command('tire-traction x')
    def main(argv=None):
        outs = common.Outputs(True)
        outs.file('--json', o)
        outs.prepare()
        with outs:
            outs.write_text('--json', 'new')
            common._received.append(signal.SIGTERM)      # received; its exception lost
            outs.commit()
        return 0

    assert main([]) == 143
    assert capsys.readouterr().err.strip() == \
        'tire-traction x: interrupted (SIGTERM): nothing written (earlier outputs kept)'
    assert o.read_text() == 'old' and leftovers(tmp_path) == []
    assert signal.getsignal(signal.SIGTERM) is not common._raise_interrupted   # restored
