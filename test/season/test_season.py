"""``tire-traction season``: a synthetic season (two tractors on two fields, made by the
package's own synthesiser at test time) scored on the local pool; every run's numbers equal
those of ``replay --json`` and ``calibrate --out`` on the same bag; season.json validates
against its schema; the summaries are recomputed here from the runs; a damaged bag fails
alone; a second call computes nothing, a new or touched bag is computed alone; a killed
worker fails its bag alone and an interrupted season resumes with nothing lost."""
import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from tire_traction import schemas
from tire_traction.cli import calibrate, make_bag, replay, season
from tire_traction.cli import map as map_cli
from tire_traction.resources import bag_path, config_path
from tire_traction.synth.season import FIELDS, TRACTORS

ROOT = Path(__file__).resolve().parents[2]
MFWD = str(config_path('mfwd_tractor.yaml'))
FIELD = str(config_path('field_zones.yaml'))
ENV = {**os.environ, 'PYTHONPATH': str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', '')}
#: per-call keys of a run (not numbers of the bag)
VOLATILE = {'cached', 'elapsed_s', 'cpu_s', 'worker'}


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('season')
    assert make_bag.main(['--kind', 'season', str(root / 'bags'), '--days', '1']) == 0
    return root


def _season(args):
    return season.main([str(a) for a in args])


def _doc(out):
    return json.loads((Path(out) / 'season.json').read_text())


@pytest.fixture(scope='module')
def scored(bags):
    out = bags / 'out'
    assert _season([bags / 'bags', '--tractor-params', f'mfwd={MFWD}', '--out', out,
                    '--jobs', '2']) == 0
    return out, _doc(out)


def test_the_season_is_found_in_path_order_with_its_labels(scored):
    _, doc = scored
    runs = doc['runs']
    assert [r['bag'] for r in runs] == sorted(r['bag'] for r in runs)
    assert len(runs) == len(FIELDS) * len(TRACTORS) == doc['bags'] == doc['scored']
    assert {(r['field'], r['tractor']) for r in runs} == \
        {(f, t) for f in FIELDS for t in TRACTORS}
    for r in runs:
        assert Path(r['bag']).parent.name == r['field']
        assert Path(r['bag']).name.startswith(r['tractor'] + '_')
        assert r['status'] == 'ok' and r['cached'] is False and r['error'] is None
        assert r['level'] == ('tractor' if r['tractor'] == 'mfwd' else 'single_wheel')
        assert r['params'] == (MFWD if r['tractor'] == 'mfwd' else None)
    schemas.validate(doc, 'season')      # the embedded replay, calibrate, map documents too


def test_every_run_equals_replay_and_calibrate_on_its_bag(scored, tmp_path, capsys):
    _, doc = scored
    for r in doc['runs']:
        par = ['--params', r['params']] if r['params'] else []
        j = tmp_path / 'r.json'
        assert replay.main([r['bag'], '--json', str(j), '--quiet', '--force'] + par) == 0
        assert json.loads(j.read_text()) == r['replay'], r['bag']
        assert r['metrics'] == r['replay']['metrics']
        assert calibrate.main([r['bag'], '--json', str(j), '--force'] + par) == 0
        cal = json.loads(j.read_text())
        assert cal['model'] == 'elliptic' and cal['level'] == r['level']
        assert cal == r['calibration'], r['bag']
        schemas.validate(r['replay'], 'replay')
        schemas.validate(r['calibration'], 'calibrate')
    capsys.readouterr()


def test_the_run_summaries_are_those_of_its_points(scored):
    _, doc = scored
    for r in doc['runs']:
        pts = r['replay']['points']
        assert r['usable_passes'] == len(pts) and r['passes'] == len(r['replay']['passes'])
        assert r['mean_slip'] == pytest.approx(np.mean([p['slip'] for p in pts]), rel=1e-12)
        assert doc['schema_version'] == schemas.version('season') == 1
        assert r['mean_net_traction_n'] == pytest.approx(
            np.mean([p['measured_net_traction_n'] for p in pts]), rel=1e-12)
        eff = (r['replay'].get('efficiency') or {}).get('points')
        if r['tractor'] == 'mfwd':      # wheel torques in the MFWD bags: a measured TE
            assert 0.3 < r['mean_efficiency'] < 0.9
            assert r['mean_efficiency'] == pytest.approx(
                np.mean([e['measured_efficiency'] for e in eff]), rel=1e-12)
        else:
            assert r['mean_efficiency'] is None
        rd = Reader(r['bag'])           # rosbags' own reading of the bag's time span
        with rd:
            span = (rd.end_time - rd.start_time) / 1e9
        assert abs(r['duration_s'] - span) <= 1e-9 + 1e-9 * span
        assert r['map'] is None and r['map_skipped']
        assert r['curves']['slip'][0] == 0.0 and len(r['curves']['slip']) == 141


def test_field_and_tractor_summaries(scored):
    _, doc = scored
    for name, f in doc['fields'].items():
        runs = [r for r in doc['runs'] if r['field'] == name]
        assert f['runs'] == len(runs) and f['tractors'] == sorted(TRACTORS)
        n = sum(r['usable_passes'] for r in runs)
        assert f['mean_slip'] == pytest.approx(
            sum(r['mean_slip'] * r['usable_passes'] for r in runs) / n)
        for pname, ent in f['soil'].items():
            ests = [(r['calibration']['parameters'][pname]['value'],
                     r['calibration']['parameters'][pname]['stderr']) for r in runs]
            w = [1 / s ** 2 for _, s in ests]
            value = sum(wi * v for wi, (v, _) in zip(w, ests)) / sum(w)
            se = 1 / math.sqrt(sum(w))
            assert ent['combined']['value'] == pytest.approx(value, rel=1e-12)
            assert ent['combined']['ci95'] == pytest.approx([value - 1.96 * se,
                                                             value + 1.96 * se], rel=1e-4)
        # each run's interval holds the field's synthetic soil (this seed), the combined
        # interval is narrower than any run's
        for pname, truth in FIELDS[name].items():
            ent = f['soil'][pname]
            assert [e['bag'] for e in ent['estimates']] == [r['bag'] for r in runs]
            for e in ent['estimates']:
                assert e['ci95'][0] < truth < e['ci95'][1], (name, pname, e)
            width = ent['combined']['ci95'][1] - ent['combined']['ci95'][0]
            assert width < min(e['ci95'][1] - e['ci95'][0] for e in ent['estimates'])
    assert doc['tractors']['mfwd']['levels'] == ['tractor']
    assert doc['tractors']['u650']['levels'] == ['single_wheel']
    rm = [r['metrics']['elliptic']['rmsd_n'] for r in doc['runs'] if r['tractor'] == 'u650']
    assert doc['tractors']['u650']['metrics']['elliptic']['mean_rmsd_n'] == \
        pytest.approx(sum(rm) / len(rm))


def test_season_csv_has_one_row_per_run(scored):
    out, doc = scored
    rows = list(csv.DictReader((out / 'season.csv').open()))
    assert [r['bag'] for r in rows] == [r['bag'] for r in doc['runs']]
    for row, r in zip(rows, doc['runs']):
        assert float(row['mean_net_traction_n']) == r['mean_net_traction_n']
        assert float(row['soil.cohesion_kpa']) == \
            r['calibration']['parameters']['soil.cohesion_kpa']['value']
        assert row['status'] == 'ok' and row['error'] == ''


@pytest.fixture(scope='module')
def field_season(tmp_path_factory):
    """The bundled field run (GNSS position, two soil zones) as a season of one bag."""
    out = tmp_path_factory.mktemp('field') / 'out'
    assert _season([bag_path('field_zones'), '--params', FIELD, '--calibrate', 'none',
                    '--jobs', '1', '--out', out]) == 0
    return out, _doc(out)


def test_field_map_equals_tire_traction_map(field_season, tmp_path, capsys):
    out, doc = field_season
    run, = doc['runs']
    assert run['status'] == 'ok' and run['map_skipped'] is None
    assert run['calibration'] is None and 'calibration off' in run['calibration_skipped']
    assert map_cli.main([run['bag'], '--params', FIELD, '--out', str(tmp_path / 'm'),
                         '--quiet']) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / 'm' / 'map.geojson').read_text()) == run['map']
    schemas.validate(run['map'], 'map')
    assert len(run['map']['features']) > 0
    page = (out / 'report.html').read_text()
    assert 'map of field (none)' in page                # the map drawn in the report
    # and the season's replay of the bag is replay's with the same params (GNSS velocity)
    j = tmp_path / 'r.json'
    assert replay.main([run['bag'], '--params', FIELD, '--json', str(j), '--quiet']) == 0
    assert json.loads(j.read_text()) == run['replay']


def test_rerun_is_cached_a_damaged_bag_fails_alone_new_bags_computed(scored, bags, capsys):
    out, first = scored
    extra = bags / 'extra'
    extra.mkdir(exist_ok=True)
    (extra / 'garbage.mcap').write_bytes(b'\x89MCAP0\r\n' + os.urandom(4000))
    shutil.copytree(first['runs'][0]['bag'], extra / 'copy')        # a new bag
    args = ['--tractor-params', f'mfwd={MFWD}', '--out', out, '--jobs', '1']
    capsys.readouterr()
    assert _season([bags / 'bags', extra] + args) == 1
    err = capsys.readouterr().err
    doc = _doc(out)
    runs = {r['bag']: r for r in doc['runs']}
    bad = runs[str(extra / 'garbage.mcap')]
    assert bad['status'] == 'failed' and 'garbage.mcap' in bad['error']
    assert f"failed: {bad['bag']}: {bad['error']}" in err
    copy = runs[str(extra / 'copy')]
    assert copy['status'] == 'ok' and copy['cached'] is False
    old = [runs[r['bag']] for r in first['runs']]
    assert all(r['cached'] for r in old)                  # nothing of the first call redone
    for a, b in zip(first['runs'], old):
        assert {k: v for k, v in a.items() if k not in VOLATILE} == \
            {k: v for k, v in b.items() if k not in VOLATILE}
    # the copy's numbers are the original's (same messages): only its path differs
    assert copy['replay']['points'] == first['runs'][0]['replay']['points']
    schemas.validate(doc, 'season')      # the embedded replay, calibrate, map documents too

    # a third call: everything cached, the damaged bag's failure too (its files unchanged)
    assert _season([bags / 'bags', extra] + args) == 1
    assert all(r['cached'] for r in _doc(out)['runs'])
    # a bag whose file changes (mtime) is computed again, alone
    f = next(Path(first['runs'][1]['bag']).glob('*.mcap'))
    st = f.stat()
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert _season([bags / 'bags', extra] + args) == 1
    assert [r['bag'] for r in _doc(out)['runs'] if not r['cached']] == [first['runs'][1]['bag']]


def test_usage_errors_exit_2(bags, tmp_path, capsys):
    cases = [
        ([tmp_path / 'nope'], 'no such file'),
        ([tmp_path], 'no bag'),
        ([bags / 'bags', '--jobs', '0'], '--jobs'),
        ([bags / 'bags', '--jobs', '100000'], '[1, 256]'),
        ([bags / 'bags', '--scheduler-timeout', 'nan'], '--scheduler-timeout'),
        ([bags / 'bags', '--report-plots', '-1'], '--report-plots'),
        ([bags / 'bags', '--out', Path(MFWD)], 'not a directory'),
        ([bags / 'bags', '--out', ROOT / 'docs'], 'not a season directory'),
        ([bags / 'bags', '--out', bags / 'bags' / 'north' / 'u650_day1' / 'o'],
         'inside the input bag'),
        ([bags / 'bags', '--params', tmp_path / 'missing.yaml'], '--params'),
        ([bags / 'bags', '--tractor-params', 'mfwd'], 'NAME=FILE'),
        ([bags / 'bags', '--models', 'bogus'], 'bogus'),
        ([bags / 'bags', '--calibrate', 'bogus'], '--calibrate'),
        ([bags / 'bags', '--scheduler', '127.0.0.1:1'], 'tcp://'),
        ([bags / 'bags', '--out', tmp_path / 'o', '--scheduler', 'tcp://127.0.0.1:1',
          '--scheduler-timeout', '0.5'], 'cannot connect'),
    ]
    for args, words in cases:
        capsys.readouterr()
        assert _season(args) == 2, args
        assert not (bags / 'bags' / 'north' / 'u650_day1' / 'o').exists()
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and 'tire-traction season: error:' in err[0] and words in err[0], \
            (args, err)


# ----------------------------------------------------------------------------- kill / resume
def _children(pid):
    out = []
    for d in Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                if int((d / 'stat').read_text().rsplit(')', 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _holder(pid, path):
    """The child process of ``pid`` that has ``path`` open."""
    for c in _children(pid):
        try:
            for fd in Path(f'/proc/{c}/fd').iterdir():
                if os.readlink(fd) == str(path):
                    return c
        except OSError:
            pass
    return None


def _until(cond, timeout_s, what):
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f'timed out ({timeout_s} s) waiting for {what}')


def _open_writer(fifo):
    def attempt():
        try:
            return os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        except OSError:          # ENXIO: no reader yet
            return None
    return _until(attempt, 60, 'a worker to open the stuck bag')


def test_killed_worker_fails_its_bag_alone_and_interrupted_season_resumes(bags, tmp_path):
    """A bag a worker cannot finish (a FIFO nobody writes: the read blocks) is sorted first;
    Ctrl-C (SIGINT) once some bags are cached -> exit 130, finished results kept; the same
    command again, kill -9 of the stuck worker -> that bag fails with the reason, the others
    are scored or come from the cache; then without it, everything from the cache."""
    stuck = bags / 'a_stuck'           # sorted before the season's bags
    stuck.mkdir()
    fifo = stuck / 'stuck.db3'
    os.mkfifo(fifo)
    out = tmp_path / 'out'
    cmd = [sys.executable, '-m', 'tire_traction.cli', 'season', str(fifo), str(bags / 'bags'),
           '--tractor-params', f'mfwd={MFWD}', '--out', str(out), '--jobs', '2']

    # 1. interrupted: Ctrl-C once some results are cached
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        fd = _open_writer(fifo)
        _until(lambda: len(list((out / 'cache').glob('*.json'))) >= 2, 120, 'cached results')
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(10)
        os.close(fd)
    assert p.returncode == 130, err
    assert 'interrupted' in err and 'resumes' in err
    cached_before = {json.loads(f.read_text())['replay']['bag']['path']
                     for f in (out / 'cache').glob('*.json')}
    assert len(cached_before) >= 2 and not _children(p.pid)

    # 2. the same command and a second stuck bag: both workers stuck, the one on the first
    # is killed with SIGKILL; a new worker scores the remaining bags while the other worker
    # is still stuck (released only once every bag is cached)
    fifo2 = stuck / 'stuck2.db3'
    os.mkfifo(fifo2)
    p = subprocess.Popen(cmd[:5] + [str(fifo2)] + cmd[5:], env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    fds = []
    try:
        fds.append(_open_writer(fifo))
        fds.append(_open_writer(fifo2))
        victim = _until(lambda: _holder(p.pid, fifo), 30, 'the worker holding the FIFO')
        os.kill(victim, signal.SIGKILL)
        _until(lambda: len(list((out / 'cache').glob('*.json'))) >= 4, 120,
               'the other bags scored by the new worker')
        os.close(fds.pop())             # the second stuck bag: end of file, not a bag
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(10)
        for fd in fds:
            os.close(fd)
    assert p.returncode == 1, err
    doc = _doc(out)
    runs = {r['bag']: r for r in doc['runs']}
    dead = runs[str(fifo)]
    assert dead['status'] == 'failed'
    assert 'worker process died (SIGKILL) while scoring it' in dead['error']
    assert f"failed: {dead['bag']}: {dead['error']}" in err
    assert runs[str(fifo2)]['status'] == 'failed'
    # the worker's death is not the bag's fault: not cached (the next call tries again)
    assert not [f for f in (out / 'cache').glob('*.json') if f'{fifo}:' in f.read_text()]
    others = [r for b, r in runs.items() if b not in (str(fifo), str(fifo2))]
    assert len(others) == 4 and all(r['status'] == 'ok' for r in others)
    assert {r['bag'] for r in others if r['cached']} == cached_before

    # 3. without the stuck bag: every result from the cache, nothing lost or redone
    p = subprocess.run(cmd[:4] + cmd[5:], env=ENV, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    doc = _doc(out)
    assert len(doc['runs']) == 4 and all(r['cached'] for r in doc['runs'])
    assert '4 scored (4 from the cache)' in p.stdout


# ----------------------------------------------------------------------------- report.html
_PROBE = """<script>
window.addEventListener('load', () => {
  // the load event waits for every image: by now each is decoded, or broken (width 0)
  const imgs = Array.from(document.images);
  const fetched = performance.getEntriesByType('resource').map(e => e.name)
      .filter(n => !n.startsWith('data:'));
  const out = document.createElement('pre');
  out.id = 'probe';
  out.textContent = JSON.stringify({
      images: imgs.length,
      decoded: imgs.filter(i => i.complete && i.naturalWidth > 0).length,
      widths: imgs.map(i => i.naturalWidth), fetched: fetched});
  document.body.appendChild(out);
});
</script>"""


@pytest.mark.parametrize('which', ['season', 'field'])
def test_report_is_one_self_contained_page_that_a_browser_renders(which, request, tmp_path):
    """The page has no script, no external reference; loaded in headless Chromium (no
    network: every host resolves to nothing), every image decodes and nothing is fetched
    (the synthetic season; the field run, whose page has its map)."""
    import re
    from html.parser import HTMLParser
    out, _ = request.getfixturevalue('scored' if which == 'season' else 'field_season')
    page, doc = (out / 'report.html').read_text(), _doc(out)   # (another test may rerun it)
    refs, tags = [], []

    class P(HTMLParser):
        def handle_starttag(self, tag, attrs):
            tags.append(tag)
            refs.extend(v for k, v in attrs if k in ('src', 'href', 'srcset', 'data', 'action'))
    P().feed(page)
    assert not {'script', 'link', 'iframe', 'object', 'embed'} & set(tags)
    assert refs and all(r.startswith('data:image/png;base64,') for r in refs)
    assert 'url(' not in page and '@import' not in page
    ok = [r for r in doc['runs'] if r['status'] == 'ok']
    for r in doc['runs']:                      # every run in the table, its plot drawn
        assert f'<td class="l">{Path(r["bag"]).name}</td>' in page
        assert (f'<h3>{r["bag"]}</h3>' in page) == (r['status'] == 'ok')
    maps = sum(1 for f in doc['fields'] if any(r['map'] for r in doc['runs']
                                                 if r['field'] == f))
    soil = sum(1 for f in doc['fields'].values() if f['soil'])
    assert page.count('<img ') == len(ok) + soil + maps
    if which == 'season':
        assert re.search(r'soil\.cohesion_kpa \(95 % CI\)', page) and soil == 2
    else:
        assert maps == 1

    probe = tmp_path / 'probe.html'
    probe.write_text(page.replace('</body>', _PROBE + '</body>'))
    chromium = shutil.which('chromium') or shutil.which('chromium-browser')
    assert chromium, 'chromium is not installed (Debian package chromium)'
    p = subprocess.run([chromium, '--headless', '--no-sandbox', '--disable-gpu',
                        '--no-first-run', '--disable-extensions', '--disable-sync',
                        '--host-resolver-rules=MAP * ~NOTFOUND', '--virtual-time-budget=20000',
                        f'--user-data-dir={tmp_path / "profile"}', '--dump-dom',
                        probe.as_uri()], capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout)
    assert m, (p.returncode, p.stderr[-2000:])
    res = json.loads(html_unescape(m.group(1)))
    assert res['images'] == page.count('<img ') and res['decoded'] == res['images']
    assert all(w > 100 for w in res['widths'])
    assert res['fetched'] == []


def html_unescape(text):
    import html
    return html.unescape(text)


# ----------------------------------------------------------------------------- Dask
def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def test_scheduler_gives_the_local_results(scored, bags, tmp_path):
    """A real ``dask scheduler`` and ``dask worker`` (2 processes, 1 thread each) on
    127.0.0.1, started here; the season on it equals the local pool's, run for run."""
    dask = Path(sys.executable).with_name('dask')
    sf = tmp_path / 'scheduler.json'
    procs = []
    try:
        procs.append(subprocess.Popen(
            [str(dask), 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
             '--scheduler-file', str(sf)], env=ENV, cwd=tmp_path,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = _until(lambda: sf.exists() and json.loads(sf.read_text() or '{}')
                         .get('address'), 60, 'the scheduler file')
        procs.append(subprocess.Popen(
            [str(dask), 'worker', address, '--nworkers', '2', '--nthreads', '1',
             '--no-dashboard', '--local-directory', str(tmp_path / 'dask')], env=ENV,
            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        assert address.startswith('tcp://127.0.0.1:')
        out = tmp_path / 'out'
        p = subprocess.run([sys.executable, '-m', 'tire_traction.cli', 'season',
                            str(bags / 'bags'), '--tractor-params', f'mfwd={MFWD}', '--out',
                            str(out), '--scheduler', address], env=ENV, capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-3000:]
    finally:
        for proc in reversed(procs):
            _stop(proc)
    doc = _doc(out)
    assert doc['scheduler'] == address
    local = scored[1]
    assert [r['bag'] for r in doc['runs']] == [r['bag'] for r in local['runs']]
    pids = set()
    for a, b in zip(local['runs'], doc['runs']):
        assert b['cached'] is False
        assert {k: v for k, v in a.items() if k not in VOLATILE} == \
            {k: v for k, v in b.items() if k not in VOLATILE}
        pids.add(b['worker'])
    # scored by the Dask workers, not by the season's process
    assert all(int(w.rsplit(':', 1)[1]) not in (os.getpid(),) for w in pids)
    assert doc['fields'] == local['fields'] and doc['tractors'] == local['tractors']
