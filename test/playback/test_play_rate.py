"""``tire-traction play BAG --rate R`` paces the messages by their log times: message k is
published (t_k - t_0) / R seconds after the first (the player's documented rule).

Measured from outside, through the public interface only: the player runs as its own process
(``python -m tire_traction.cli play``, the ``tire-traction`` dispatcher), a subscriber here
stamps each message with the time it arrives, and the arrival times are compared with the log
times.  The time from the process start to the first message (interpreter, rclpy, discovery)
is not in the measure: only the spacing of the arrivals is.  The bag's log times are uneven
(a pause in the middle), so a player pacing by message count or by a fixed period fails too.
DDS may deliver a few messages late (never early); the checks are robust to that.
"""
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy import stats

pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from helpers.bags import T0, TW, write_bag
from helpers.dds import play_env

MS = 1_000_000
LEAD_IN = 20
# the measured part: 12 messages 30 ms apart, a 400 ms pause, 12 messages 40 ms apart
# (1.17 s of log time)
PATTERN_NS = [i * 30 * MS for i in range(12)] + \
    [330 * MS + 400 * MS + i * 40 * MS for i in range(12)]


def offsets_ns(rate):
    """Log time offsets of the bag played at ``rate``: a lead-in of LEAD_IN messages lasting
    1 s of wall time (reliable DDS may hold the first messages until the subscriber's side of
    discovery has matched the player, then deliver them in a burst), then the pattern."""
    step = int(50 * MS * rate)
    lead = [i * step for i in range(LEAD_IN)]
    return lead + [LEAD_IN * step + dt for dt in PATTERN_NS]


def _bag(tmp_path, offsets):
    rows = [(T0 + dt, 1.0 + 0.01 * i) for i, dt in enumerate(offsets)]
    return write_bag(tmp_path / 'bag', {'/ground_speed': (TW, rows)}, log_offset_ns=2 * MS)


def _play(ros, tmp_path, rate, offsets):
    """Play the bag at ``rate``; the arrival time [s] of each message and the bytes."""
    bag = _bag(tmp_path, offsets)
    node = ros.node('rate_probe')
    got = []
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(TwistStamped, '/ground_speed',
                             lambda m: got.append((time.monotonic(), bytes(m))), qos, raw=True)
    env = play_env()
    p = subprocess.Popen([sys.executable, '-m', 'tire_traction.cli', 'play', str(bag),
                          '--rate', str(rate), '--wait-subscribers', '1', '--quiet'],
                         env=env, cwd=tmp_path, stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    span = (offsets[-1] - offsets[0]) / 1e9 / rate
    try:
        ros.spin_until(lambda: len(got) >= len(offsets) or p.poll() is not None,
                       20.0 + 3 * span, step=0.005)
        # the process may exit before the last messages are taken: wait for them too
        ros.spin_until(lambda: len(got) >= len(offsets), 3.0, step=0.005)
        ros.spin_until(lambda: p.poll() is not None, 15.0)
    finally:
        if p.poll() is None:
            p.kill()
        out = p.communicate()[0]
    assert p.returncode == 0, out
    assert len(got) == len(offsets), (len(got), out)
    return np.array([t for t, _ in got]), [b for _, b in got]


@pytest.mark.parametrize('rate', [3.0, 0.6])
def test_arrivals_are_spaced_by_log_time_over_rate(ros, tmp_path, rate):
    offsets = offsets_ns(rate)
    arrivals, data = _play(ros, tmp_path, rate, offsets)
    from helpers.bags import make_msg, store
    st = store()
    assert data == [bytes(st.serialize_cdr(make_msg(st, TW, T0 + dt, 1.0 + 0.01 * i), TW))
                    for i, dt in enumerate(offsets)]          # every message, in order
    # the measured part, relative to its first message
    want = (np.array(PATTERN_NS) - PATTERN_NS[0]) / 1e9 / rate
    got = arrivals[LEAD_IN:] - arrivals[LEAD_IN]
    # DDS can hold a few messages back (a reliable repair right after matching: measured
    # bursts of ~0.2 s at the start); they arrive late, never early.  So: Theil-Sen slope of
    # arrival time against log time (robust to such outliers) is 1/rate, and most arrivals
    # are on the rule within 60 ms of their median offset
    slope = stats.theilslopes(got, want)[0]
    assert slope == pytest.approx(1.0, abs=0.1), (slope, got.round(3).tolist())
    off = got - want
    on_time = np.abs(off - np.median(off)) <= 0.06
    assert on_time.mean() >= 0.7, off.round(3).tolist()


def test_rate_max_paces_by_the_message_cap_and_clock_follows_the_bag(ros, tmp_path):
    """``--rate max``: the recorded timing is ignored, the messages go out at the
    ``--max-msgs-per-s`` cap (here 400/s: 120 messages in about 0.3 s, where the bag spans
    6 s), all of them; ``--clock`` publishes each message's log time on /clock."""
    from rosgraph_msgs.msg import Clock
    n, step = 120, 50 * MS
    rows = [(T0 + i * step, 1.0 + 0.01 * i) for i in range(n)]
    bag = write_bag(tmp_path / 'bag', {'/ground_speed': (TW, rows)}, log_offset_ns=2 * MS)
    node = ros.node('max_probe')
    got, clocks = [], []
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500,
                     reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(TwistStamped, '/ground_speed',
                             lambda m: got.append(time.monotonic()), qos, raw=True)
    node.create_subscription(Clock, '/clock', clocks.append, qos)
    env = play_env()
    p = subprocess.Popen([sys.executable, '-m', 'tire_traction.cli', 'play', str(bag),
                          '--rate', 'max', '--max-msgs-per-s', '400', '--clock',
                          '--wait-subscribers', '1'],
                         env=env, cwd=tmp_path, stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        ros.spin_until(lambda: len(got) >= n and len(clocks) >= n, 30.0, step=0.005)
        ros.spin_until(lambda: p.poll() is not None, 15.0)
    finally:
        if p.poll() is None:
            p.kill()
        out = p.communicate()[0]
    assert p.returncode == 0, out
    assert len(got) == n, (len(got), out)
    assert f'published {n} messages' in out
    span = got[-1] - got[0]
    assert 0.2 < span < 1.5, span               # ~0.3 s at the cap; the bag spans 6 s
    stamps = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert stamps == [t + 2 * MS for t, _ in rows]   # the log time of each message
