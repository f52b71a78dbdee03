"""The benchmark's own logic (bench/run_bench.py), without running a benchmark: the rate
search that estimator_rate's ratio rests on, and the per-thread CPU reading of estimator_cpu."""
import importlib.util
import os
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def rb():
    spec = importlib.util.spec_from_file_location('run_bench', ROOT / 'bench' / 'run_bench.py')
    mod = importlib.util.module_from_spec(spec)
    domain = os.environ.get('ROS_DOMAIN_ID')
    spec.loader.exec_module(mod)     # (sets ROS_* defaults; keep the test's domain)
    if domain is not None:
        os.environ['ROS_DOMAIN_ID'] = domain
    return mod


def test_bisect_converges_on_the_threshold(rb):
    # a deterministic "system" that passes up to 5000 Hz: 7 geometric halvings of
    # 200..25600 Hz end within one ~4 % step below the threshold, never above it
    b = rb.Bisect((200.0, 25600.0), 7)
    for _ in range(7):
        r = b.next_rate()
        b.report(r, r <= 5000.0)
    assert b.left == 0
    assert 5000.0 / 1.11 <= b.result <= 5000.0


def test_bisect_with_no_passing_trial_is_nan(rb):
    b = rb.Bisect((200.0, 25600.0), 3)
    for _ in range(3):
        b.report(b.next_rate(), False)
    assert b.result != b.result


def test_search_rates_interleaves_the_kinds_step_by_step(rb, monkeypatch):
    calls = []

    def fake_trial(kind, rate, seconds, executor_kind, reliability, depth, log_dir):
        calls.append((kind, rate))
        limit = {'relay': 8000.0, 'estimator': 6000.0}[kind]
        return dict(ok=rate <= limit, rate_hz=rate)

    monkeypatch.setattr(rb, 'live_trial', fake_trial)
    trials = []
    got = rb.search_rates(('estimator', 'relay'), (200.0, 25600.0), 1.0, 7, 'events',
                          'reliable', 1000, None, trials)
    # A, B, A, B, ...: a slow spell of the machine hits both searches
    assert [k for k, _ in calls] == ['estimator', 'relay'] * 7
    assert [t['step'] for t in trials] == [i // 2 for i in range(14)]
    assert 6000.0 / 1.11 <= got['estimator'] <= 6000.0
    assert 8000.0 / 1.11 <= got['relay'] <= 8000.0


@pytest.mark.skipif(not os.path.isdir('/proc/self/task'), reason='needs Linux /proc')
def test_thread_ticks_sees_a_busy_thread(rb):
    """The busy thread runs until the main thread has read the ticks (an event, not a time
    budget: on a loaded machine the thread may start after any fixed budget has passed and
    be gone before it is read)."""
    tid = []
    read = threading.Event()

    def busy():
        tid.append(threading.get_native_id())
        x = 0
        while not read.is_set():
            x += 1

    a = rb._thread_ticks()
    t = threading.Thread(target=busy)
    t.start()
    while not tid:
        time.sleep(0.001)
    mid = rb._thread_ticks()
    read.set()
    t.join(timeout=10)
    assert not t.is_alive()
    assert threading.main_thread().native_id in a
    assert tid[0] in mid and tid[0] not in a
    assert all(isinstance(v, int) and v >= 0 for v in mid.values())
