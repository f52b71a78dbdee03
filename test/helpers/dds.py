"""DDS domain ids for the tests: concurrent pytest-xdist workers never share one, and runs
of this suite going on at the same time on one machine do not either.

Fast DDS on Linux: the domain ids 0..101 give ports below the ephemeral range (7400 + 250 d
+ the participant offsets); 0 is every ROS process's default, so the tests use 1..101.

* **Workers of one run**: worker ``k`` of ``n`` (``PYTEST_XDIST_WORKER=gw<k>``,
  ``PYTEST_XDIST_WORKER_COUNT=n``; a run without xdist is worker 0 of 1) owns the ids ``d``
  with ``(d - FIRST) % n == k``: two workers are disjoint whatever each one picks.
* **Runs at the same time** (two ``make test`` on one machine): an id is used only while
  its lock file (``tire_traction-dds/<id>.lock`` in the temp folder) is held with
  ``flock``; an id another process holds is skipped.  The kernel drops a lock when its
  process ends, however it ends.
* Within its share a worker moves on to the next free id for every test (a participant a
  test left behind, e.g. a subprocess still exiting, is never in the next test's domain),
  starting at a per-run offset: the ``ROS_DOMAIN_ID`` the run was started with (``make
  test`` draws one at random and prints it), else a random one.
"""
import fcntl
import os
import random
import tempfile
from pathlib import Path

FIRST, LAST = 1, 101          # the ids used (Fast DDS/Linux safe range, without 0)
LOCK_DIR = Path(tempfile.gettempdir()) / 'tire_traction-dds'
#: the Fast DDS profile of every process of the suite (faster participant announcements and
#: writer heartbeats: discovery and the acknowledgement wait took up to 3 s each); see the file
FASTDDS_PROFILE = Path(__file__).resolve().with_name('fastdds_tests.xml')
REPO = Path(__file__).resolve().parents[2]


def fast_dds(environ) -> dict:
    """``environ`` (a mapping, changed in place) with :data:`FASTDDS_PROFILE` as the Fast DDS
    default profile, unless the caller chose one (``FASTRTPS_DEFAULT_PROFILES_FILE``):
    conftest.py sets it in ``os.environ`` for the worker and everything it starts."""
    environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(FASTDDS_PROFILE))
    return environ


def play_env() -> dict:
    """The environment of a ``tire-traction play`` subprocess: this one, this tree first on
    PYTHONPATH, and :func:`fast_dds`."""
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    return fast_dds(env)


def worker(environ=os.environ):
    """(this worker's index, the number of workers) from pytest-xdist's environment."""
    name = environ.get('PYTEST_XDIST_WORKER', '')
    n = int(environ.get('PYTEST_XDIST_WORKER_COUNT', '1') or 1)
    k = int(name[2:]) if name.startswith('gw') and name[2:].isdigit() else 0
    if not 0 <= k < n:
        raise ValueError(f'xdist worker {name!r} of {n}')
    return k, n


def share(k, n, first=FIRST, last=LAST):
    """The domain ids of worker ``k`` of ``n``: ``first..last`` with ``(d - first) % n == k``."""
    if n > last - first + 1:
        raise ValueError(f'{n} workers but only {last - first + 1} domain ids {first}..{last}')
    return list(range(first + k, last + 1, n))


def run_offset(environ=os.environ):
    """The run's offset: the ROS_DOMAIN_ID it was started with if it is one of ours."""
    try:
        d = int(environ.get('ROS_DOMAIN_ID', ''))
    except ValueError:
        return None
    return d if FIRST <= d <= LAST else None


class _Lock:
    """An exclusive, non-blocking flock on one id's lock file (None: held elsewhere)."""

    def __init__(self, fd, domain):
        self.fd, self.domain = fd, domain

    @classmethod
    def take(cls, domain, lock_dir):
        lock_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock_dir / f'{domain}.lock', os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None
        return cls(fd, domain)

    def release(self):
        if self.fd is not None:
            os.close(self.fd)          # closing the descriptor drops the flock
            self.fd = None


class Domains:
    """The domain ids one worker hands out: ``next()`` releases the id it handed out last
    and takes the next id of the share that no other process holds."""

    def __init__(self, k, n, offset=None, lock_dir=LOCK_DIR):
        self.ids = share(k, n)
        self.lock_dir = Path(lock_dir)
        if offset is None:
            offset = random.randint(FIRST, LAST)
        # start at the id of the share at or after the run's offset
        self._i = ((int(offset) - FIRST) // n - 1) % len(self.ids)
        self._held = None
        self.current = None            #: the id handed out last


    def next(self):
        if self._held is not None:
            self._held.release()
            self._held = None
        for _ in range(len(self.ids)):
            self._i = (self._i + 1) % len(self.ids)
            lock = _Lock.take(self.ids[self._i], self.lock_dir)
            if lock is not None:
                self._held = lock
                self.current = lock.domain
                return self.current
        # every id of the share is held by other runs: share one rather than fail
        self._i = (self._i + 1) % len(self.ids)
        self.current = self.ids[self._i]
        return self.current

    def close(self):
        if self._held is not None:
            self._held.release()
            self._held = None
