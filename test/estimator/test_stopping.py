"""Stopping the node the way systemd, ``docker stop`` and ``ros2 launch`` do (SIGTERM) and
the way a terminal does (SIGINT), at random moments, start-up included, while a separate
plain rclpy process feeds it at 200 Hz per topic: every stop exits 0, prints no traceback,
and leaves either no log or a closed one that reads back without damage.

The moment is drawn from when the process has installed its signal handlers (read from
/proc/<pid>/status SigCgt): before that the interpreter itself is still starting (~50 ms)
and has Python's default behaviour.  ``TT_STOP_TRIALS`` (default 5) stops per signal and
executor; ``make bench`` runs the long version.
"""
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip('rclpy')
from tire_traction.bagio import BagReader

HERE = Path(__file__).resolve().parent
FEEDER = HERE.parent / 'helpers' / 'feeder.py'
TRIALS = int(os.environ.get('TT_STOP_TRIALS', '5'))


def _handlers_installed(pid) -> bool:
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('SigCgt:'):
                    mask = int(line.split()[1], 16)
                    return bool(mask & (1 << (signal.SIGINT - 1))) and \
                        bool(mask & (1 << (signal.SIGTERM - 1)))
    except OSError:
        pass
    return False


@pytest.fixture
def feeder(ros_env):
    p = subprocess.Popen([sys.executable, str(FEEDER), '200'], env=ros_env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        yield p
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _logged_inputs(log_dir) -> int:
    """Input messages the node's log says it has (metadata.yaml, rewritten every second)."""
    for meta in Path(log_dir).glob('*/metadata.yaml'):
        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
        except Exception:
            return 0
        return sum(t['message_count'] for t in info['topics_with_message_count']
                   if not t['topic_metadata']['name'].startswith('/tire_traction_estimator'))
    return 0


def stop_once(env, log_dir, sig, delay_s, executor, fed=False):
    """Start the node, send ``sig`` ``delay_s`` after its handlers are in (with ``fed``:
    after it has logged inputs from the feeder, however long discovery takes under load);
    (rc, output)."""
    proc = subprocess.Popen(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', f'log_dir:={log_dir}', '-p', f'executor:={executor}',
         '-p', 'log_flush_period_s:=0.1'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 60
        while not _handlers_installed(proc.pid):
            assert proc.poll() is None and time.monotonic() < end, 'no signal handlers'
            time.sleep(0.001)
        if fed:
            end = time.monotonic() + 60
            while _logged_inputs(log_dir) == 0:
                assert proc.poll() is None and time.monotonic() < end, 'never fed'
                time.sleep(0.05)
        time.sleep(delay_s)
        proc.send_signal(sig)
        out = proc.communicate(timeout=60)[0].decode(errors='replace')
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out


def check_log(log_dir):
    """Either no run directory, or one closed log that reads without damage."""
    runs = list(Path(log_dir).iterdir()) if Path(log_dir).exists() else []
    assert len(runs) <= 1, runs
    for run in runs:
        meta = yaml.safe_load((run / 'metadata.yaml').read_text())
        assert meta['rosbag2_bagfile_information']['custom_data']['tire_traction.closed'] \
            == 'true', run
        with BagReader(run) as bag:
            n = sum(1 for _ in bag.messages())
            assert not bag.truncated and not bag.warnings, (run, bag.warnings)
        return n
    return None


@pytest.mark.parametrize('executor,trials', [('events', TRIALS), ('single', max(2, TRIALS // 2))])
@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_stop_at_random_moments(feeder, ros_env, tmp_path, sig, executor, trials):
    rng = random.Random(f'{sig}-{executor}')
    logged = []
    for k in range(trials):
        # the first draw lands in the start-up (rclpy import, init, node construction), the
        # last one while the node is being fed (after discovery, however long it takes), the
        # others anywhere in the first 2.5 s
        last = k == trials - 1
        delay = rng.uniform(0.0, 0.4) if k == 0 else rng.uniform(0.0, 0.5 if last else 2.5)
        log_dir = tmp_path / f'run{k}'
        rc, out = stop_once(ros_env, log_dir, sig, delay, executor, fed=last)
        assert rc == 0, f'{sig.name} after {delay:.3f} s: exit {rc}\n{out[-3000:]}'
        assert 'Traceback' not in out and 'RCLError' not in out, \
            f'{sig.name} after {delay:.3f} s:\n{out[-3000:]}'
        logged.append(check_log(log_dir))
    assert any(n for n in logged if n), 'no trial logged any input: the feeder did not reach it'


@pytest.mark.parametrize('gap_s', [0.0, 0.01, 0.05, 0.3])
def test_second_signal_during_shutdown_is_harmless(feeder, ros_env, tmp_path, gap_s):
    """SIGTERM (launch, systemd), then an impatient Ctrl-C ``gap_s`` later: the shutdown
    already under way finishes cleanly.  The gaps land the SIGINT during the spin's exit, the
    log's close, rclpy's shutdown and after ``main`` has returned (where restoring Python's
    default handler turned it into exit -2)."""
    proc = subprocess.Popen(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', f'log_dir:={tmp_path / "logs"}'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 60
        while not _handlers_installed(proc.pid):
            assert proc.poll() is None and time.monotonic() < end, 'no signal handlers'
            time.sleep(0.001)
        end = time.monotonic() + 60
        while _logged_inputs(tmp_path / 'logs') == 0:
            assert proc.poll() is None and time.monotonic() < end, 'never fed'
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        time.sleep(gap_s)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        out = proc.communicate(timeout=60)[0].decode(errors='replace')
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0 and 'Traceback' not in out, (proc.returncode, out[-3000:])
    check_log(tmp_path / 'logs')
