"""``tire-traction map`` under the one output rule of the command-line tools (docs/faults.md,
"Outputs, options and interrupts"; cli/common.py ``Outputs``, ``command``, ``Number``): the
three map files are checked and reserved before anything is computed, moved into place
together, never written into an input or through a symbolic link; a bad ``--cell-m`` is one
line; SIGTERM leaves what was there.

The bag is a copy of bags/field_zones in tmp_path; "intact" is SHA-256 of every file."""
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tire_traction.field as field
from tire_traction.cli import map as map_cli

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / 'config' / 'field_zones.yaml'
NAMES = ('map.geojson', 'map.png', 'map.mcap')
PROG = 'tire-traction map'


def digest(path) -> dict:
    """{relative path: sha256} of every file under a directory."""
    p = Path(path)
    return {str(f.relative_to(p)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(p.rglob('*')) if f.is_file()}


def leftovers(d) -> list:
    return sorted(x.name for x in Path(d).iterdir() if '.tmp-' in x.name)


def one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f'{PROG}: error:'), err
    return err[0]


@pytest.fixture
def bag(tmp_path):
    shutil.copytree(ROOT / 'bags' / 'field_zones', tmp_path / 'field_zones')
    return tmp_path / 'field_zones'


@pytest.fixture
def old_map(tmp_path):
    """A directory holding an earlier map (distinct contents per file) and its digest."""
    d = tmp_path / 'old_map'
    d.mkdir()
    for n in NAMES:
        (d / n).write_bytes(f'earlier {n}\n'.encode())
    return d, digest(d)


@pytest.fixture
def no_computing(monkeypatch):
    """build_field_map must not run: a refusal comes before any computing."""
    def refuse(*a, **k):
        raise AssertionError('build_field_map ran before the outputs were checked')
    monkeypatch.setattr(field, 'build_field_map', refuse)


def test_out_is_the_bag_refused_and_the_bag_byte_identical(bag, capsys, no_computing):
    before = digest(bag)
    assert map_cli.main([str(bag), '--params', str(PARAMS), '--out', str(bag),
                         '--force']) == 2
    line = one_error(capsys)
    assert '--out' in line and 'inside the input BAG' in line and str(bag) in line
    assert digest(bag) == before and leftovers(bag) == []
    # a directory inside the bag too
    assert map_cli.main([str(bag), '--out', str(bag / 'maps'), '--force']) == 2
    assert 'inside the input BAG' in one_error(capsys)
    assert digest(bag) == before and not (bag / 'maps').exists()


def test_symlinked_out_refused_the_target_intact(bag, old_map, tmp_path, capsys,
                                                 no_computing):
    d, before = old_map
    link = tmp_path / 'link'
    link.symlink_to(d)
    assert map_cli.main([str(bag), '--params', str(PARAMS), '--out', str(link),
                         '--force']) == 2
    assert 'symbolic link' in one_error(capsys)
    assert link.is_symlink() and digest(d) == before and leftovers(d) == []
    # a dangling link: refused, not created through
    dangling = tmp_path / 'dangling'
    dangling.symlink_to(tmp_path / 'nowhere')
    assert map_cli.main([str(bag), '--out', str(dangling)]) == 2
    assert 'symbolic link' in one_error(capsys)
    assert not (tmp_path / 'nowhere').exists()
    # one of the three files a link: refused too
    (d / 'map.png').unlink()
    (d / 'map.png').symlink_to(bag / 'metadata.yaml')
    bag_before = digest(bag)
    assert map_cli.main([str(bag), '--out', str(d), '--force']) == 2
    assert 'map.png' in one_error(capsys) and digest(bag) == bag_before


@pytest.mark.parametrize('value', ['0', 'nan', '1e9', '0.4', '-25', 'inf', 'x'])
def test_bad_cell_size_one_line_exit_2(bag, tmp_path, capsys, value, no_computing):
    assert map_cli.main([str(bag), '--out', str(tmp_path / 'o'), '--cell-m', value]) == 2
    line = one_error(capsys)
    assert '--cell-m' in line and '[0.5, 10000]' in line and repr(value) in line
    assert not (tmp_path / 'o').exists()


def test_cell_size_range_in_help(capsys):
    with pytest.raises(SystemExit) as exc:
        map_cli._parser().parse_args(['--help'])
    assert exc.value.code == 0
    assert 'a finite number in [0.5, 10000] [m]' in ' '.join(capsys.readouterr().out.split())


def test_existing_map_without_force_refused_and_unchanged(bag, old_map, capsys,
                                                          no_computing):
    d, before = old_map
    (d / 'map.geojson').unlink()           # one file missing, two there: still refused
    before.pop('map.geojson')
    assert map_cli.main([str(bag), '--params', str(PARAMS), '--out', str(d)]) == 2
    line = one_error(capsys)
    assert 'exists (use --force' in line and 'map.png' in line
    assert digest(d) == before and leftovers(d) == [] and not (d / 'map.geojson').exists()


def test_force_replaces_the_three_files_and_leaves_no_temporary(bag, old_map, capsys):
    d, before = old_map
    assert map_cli.main([str(bag), '--params', str(PARAMS), '--out', str(d), '--force',
                         '--quiet']) == 0
    after = digest(d)
    assert sorted(after) == sorted(NAMES) and leftovers(d) == []
    assert all(after[n] != before[n] for n in NAMES)
    assert (d / 'map.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert (d / 'map.mcap').read_bytes()[:8] == b'\x89MCAP0\r\n'


def test_names_reserved_before_computing_and_removed_on_failure(bag, old_map, capsys,
                                                              monkeypatch):
    """When build_field_map starts, the three temporary names exist beside the old files;
    a failure there removes them and leaves the old map."""
    from tire_traction.errors import FieldError
    d, before = old_map
    seen = []

    def failing(*a, **k):
        seen.append(leftovers(d))
        raise FieldError('failing on purpose')
    monkeypatch.setattr(field, 'build_field_map', failing)
    assert map_cli.main([str(bag), '--params', str(PARAMS), '--out', str(d), '--force']) == 2
    assert 'failing on purpose' in one_error(capsys)
    assert len(seen) == 1 and sorted(n.split('.tmp-')[0] for n in seen[0]) == \
        ['.map', '.map', '.map'] and {os.path.splitext(n)[1] for n in seen[0]} == \
        {'.geojson', '.png', '.mcap'}
    assert digest(d) == before and leftovers(d) == []


def test_library_write_keeps_its_rule(bag, old_map):
    """FieldMap.write(out_dir, force) (what ``season`` calls) writes the same three files
    (the same bytes for the GeoJSON as the command line) and refuses without force."""
    from tire_traction.cli.common import load_node_params
    from tire_traction.errors import FieldError
    d, before = old_map
    fmap = field.build_field_map([bag], load_node_params(PARAMS))
    with pytest.raises(FieldError, match='exist'):
        fmap.write(d)
    assert digest(d) == before
    paths = fmap.write(d / 'new')
    assert paths == [str(d / 'new' / n) for n in NAMES] and leftovers(d / 'new') == []
    assert map_cli.main([str(bag), '--params', str(PARAMS), '--out', str(d / 'cli'),
                         '--quiet']) == 0
    assert (d / 'cli' / 'map.geojson').read_bytes() == (d / 'new' / 'map.geojson').read_bytes()


def _start(argv, cwd):
    return subprocess.Popen([sys.executable, '-m', 'tire_traction.cli', 'map', *argv],
                            cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)


def _sigterm_when(proc, ready, timeout=60.0) -> str:
    """SIGTERM to ``proc`` once ``ready()`` holds [bounded wait]; its stderr."""
    try:
        end = time.monotonic() + timeout
        while time.monotonic() < end and proc.poll() is None and not ready():
            time.sleep(0.01)
        assert ready(), f'not ready (exit {proc.poll()})'
        proc.send_signal(signal.SIGTERM)
        return proc.communicate(timeout=60)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_sigterm_during_a_map_run_keeps_the_old_map(bag, old_map, tmp_path):
    d, before = old_map
    p = _start([str(bag), '--params', str(PARAMS), '--out', str(d), '--force'], tmp_path)
    err = _sigterm_when(p, lambda: bool(leftovers(d)))   # reserved: the map is computing
    assert p.returncode == 143, err
    assert err.strip().splitlines() == [f'{PROG}: interrupted (SIGTERM): nothing written '
                                        '(earlier outputs kept)'], err
    assert digest(d) == before and leftovers(d) == []


def test_sigterm_with_a_new_out_directory_leaves_no_directory(bag, tmp_path):
    out = tmp_path / 'new' / 'map_dir'
    p = _start([str(bag), '--params', str(PARAMS), '--out', str(out)], tmp_path)
    err = _sigterm_when(p, out.is_dir)
    assert p.returncode == 143, err
    assert not (tmp_path / 'new').exists() and os.listdir(tmp_path) == ['field_zones']
