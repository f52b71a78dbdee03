"""How make test shares the suite between its pytest-xdist workers (helpers/xdist_groups.py,
docs/testing.md "The suite in parallel"): a real ``pytest -n 2 --dist loadgroup`` in a
temporary directory with this suite's hook runs every test of a group on one worker (what
pytest-xdist 3.8 no longer achieves by itself under pytest 9.2), a module cut in two groups
on one worker per half, and the longest units are handed out first."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import xdist_groups

pytest.importorskip('xdist')
TEST_DIR = Path(__file__).resolve().parent

CONFTEST = f"""
import sys
sys.path.insert(0, {str(TEST_DIR)!r})
import pytest
from helpers import xdist_groups
xdist_groups.SHARED_SETUP = {{'test_shared.py': 'one fixture', 'test_halves.py': 'halves'}}
xdist_groups.SPLIT = {{'test_halves.py': 2}}
xdist_groups.LONG_FIRST = ('test_plain.py::test_long',)

@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    if getattr(config.option, 'loadgroup', False):
        xdist_groups.order(items)
        xdist_groups.apply_groups(items)
"""
SLEEPY = """import time, pytest
{mark}
@pytest.mark.parametrize('i', range({n}))
def test_{name}(i):
    time.sleep(0.05)
"""


def test_groups_run_on_one_worker_each(tmp_path):
    (tmp_path / 'conftest.py').write_text(CONFTEST)
    (tmp_path / 'test_marked.py').write_text(SLEEPY.format(
        mark="pytestmark = pytest.mark.xdist_group('g')", n=6, name='marked'))
    (tmp_path / 'test_shared.py').write_text(SLEEPY.format(mark='', n=6, name='shared'))
    (tmp_path / 'test_halves.py').write_text(SLEEPY.format(mark='', n=8, name='halves'))
    (tmp_path / 'test_plain.py').write_text(SLEEPY.format(mark='', n=8, name='plain')
                                            + '\n\ndef test_long():\n    pass\n')
    r = subprocess.run([sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', '-n', '2',
                        '--dist', 'loadgroup', '-v', str(tmp_path)], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    runs = re.findall(r'\[(gw\d)\] \[ *\d+%\] PASSED (\S+)', r.stdout)
    assert len(runs) == 6 + 6 + 8 + 9, r.stdout[-3000:]
    where = {}
    for worker, nodeid in runs:
        group = nodeid.split('@')[1] if '@' in nodeid else None
        where.setdefault(group, set()).add(worker)
    assert where['g'] and len(where['g']) == 1
    assert len(where['test_shared.py']) == 1
    assert len(where['test_halves.py#1']) == 1 and len(where['test_halves.py#2']) == 1
    assert sum(1 for _, n in runs if n.endswith('@test_halves.py#1')) == 4
    # the plain tests are not grouped (handed out one by one)
    assert not any('@' in n for _, n in runs if n.startswith('test_plain.py'))


def test_order_puts_the_listed_units_first_and_keeps_the_rest():
    class Item:
        def __init__(self, nodeid):
            self.nodeid = nodeid
    names = ['a.py::t1', 'b.py::t1', 'c.py::t1', 'b.py::t2', 'd.py::t1']
    items = [Item(n) for n in names]
    saved = xdist_groups.LONG_FIRST
    try:
        xdist_groups.LONG_FIRST = ('d.py', 'b.py::t2')
        xdist_groups.order(items)
    finally:
        xdist_groups.LONG_FIRST = saved
    assert [i.nodeid for i in items] == ['d.py::t1', 'b.py::t2', 'a.py::t1', 'b.py::t1',
                                         'c.py::t1']


def test_every_listed_module_exists():
    root = TEST_DIR.parent
    for name in (*xdist_groups.SHARED_SETUP, *xdist_groups.SPLIT,
                 *(u.split('::')[0] for u in xdist_groups.LONG_FIRST)):
        assert (root / name).is_file(), name
