"""The suite's DDS isolation (test/helpers/dds.py, test/conftest.py): pytest-xdist workers
get disjoint domain ids, a domain another process holds is skipped, every ROS test gets a
domain of its own."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import dds

HELPERS = Path(__file__).resolve().parent / 'helpers'


@pytest.mark.parametrize('n', [1, 2, 3, 4, 7])
def test_worker_shares_are_disjoint_and_cover_the_safe_range(n):
    shares = [dds.share(k, n) for k in range(n)]
    ids = [d for s in shares for d in s]
    assert len(ids) == len(set(ids))                       # disjoint
    assert sorted(ids) == list(range(1, 102))              # 1..101: no 0, nothing above 101
    for k, s in enumerate(shares):
        assert all((d - 1) % n == k for d in s)


def test_worker_index_from_xdist_environment():
    assert dds.worker({}) == (0, 1)
    assert dds.worker({'PYTEST_XDIST_WORKER': 'gw1', 'PYTEST_XDIST_WORKER_COUNT': '2'}) == (1, 2)
    with pytest.raises(ValueError):
        dds.worker({'PYTEST_XDIST_WORKER': 'gw2', 'PYTEST_XDIST_WORKER_COUNT': '2'})
    assert dds.run_offset({'ROS_DOMAIN_ID': '57'}) == 57
    assert dds.run_offset({'ROS_DOMAIN_ID': '0'}) is None        # 0: every ROS process's
    assert dds.run_offset({'ROS_DOMAIN_ID': 'x'}) is None


def test_two_runs_at_once_never_hold_the_same_domain(tmp_path):
    """Two allocators of the same share (two runs started together, same offset) in one
    process: while each holds an id the other never gets it."""
    a = dds.Domains(0, 2, offset=11, lock_dir=tmp_path)
    b = dds.Domains(0, 2, offset=11, lock_dir=tmp_path)
    seen = set()
    for _ in range(120):
        x, y = a.next(), b.next()
        assert x != y and (x - 1) % 2 == 0 and (y - 1) % 2 == 0
        seen.add(x)
    assert len(seen) > 10                                  # it moves on, test after test
    a.close()
    b.close()


def test_a_domain_held_by_another_process_is_skipped(tmp_path):
    """A child process holds the lock of id 21 (worker 0 of 4: 1, 5, 9, ... 21, 25): the
    allocator starting at 21 takes 25; after the child has ended, 21 is free again."""
    code = ('import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); '
            'fcntl.flock(fd, fcntl.LOCK_EX); print("held", flush=True); sys.stdin.read()')
    p = subprocess.Popen([sys.executable, '-c', code, str(tmp_path / '21.lock')],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == 'held'
        d = dds.Domains(0, 4, offset=21, lock_dir=tmp_path)
        assert d.next() == 25
        d.close()
    finally:
        p.stdin.close()
        p.wait(timeout=10)
    d = dds.Domains(0, 4, offset=21, lock_dir=tmp_path)
    assert d.next() == 21
    d.close()


_seen = []


@pytest.mark.parametrize('i', range(3))
def test_each_ros_test_has_its_own_domain_of_this_workers_share(ros_env, i):
    k, n = dds.worker()
    d = int(os.environ['ROS_DOMAIN_ID'])
    assert d == int(ros_env['ROS_DOMAIN_ID'])
    assert 1 <= d <= 101 and (d - 1) % n == k
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert d not in _seen
    _seen.append(d)
