"""Issue 21, play and signals: SIGTERM / SIGINT as systemd, ``docker stop``, ``timeout`` and a
terminal send them to a real ``tire-traction play`` process -- while it publishes, and while
it sleeps until the next message's time (``--rate 1e-9``: the second message is due in
~300 years) -- stop it within a bounded time with exit 0 and no traceback."""
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message

from tire_traction.bagio.writer import BagWriter

from helpers.dds import play_env
from tire_traction.playback.player import POLL_S

#: what "bounded" means here: the player looks at the flag every POLL_S (0.05 s); the rest is
#: destroying the node and shutting rclpy down on a shared, loaded 2-core machine
STOP_WITHIN_S = 5.0


def _bag(tmp_path, n=50):
    with BagWriter(path=str(tmp_path / 'bag')) as w:
        ch = w.add_topic('/ground_speed', 'geometry_msgs/msg/TwistStamped')
        for i in range(n):
            g = TwistStamped()
            g.twist.linear.x = float(i)
            w.write(ch, serialize_message(g), 5_000_000_000 + i * 10_000_000)
    return str(tmp_path / 'bag')


def _env():
    return play_env()


def _start(ros, tmp_path, prefix, *args, n=50):
    """The player of an ``n``-message bag in a subprocess (under ``prefix``, e.g. coreutils
    ``timeout``), and a subscriber here; returns (process, received list) once the first
    message is in."""
    node = ros.node('sink')
    got = []
    node.create_subscription(TwistStamped, '/ground_speed', got.append, QoSProfile(depth=1000),
                             raw=True)
    p = subprocess.Popen([*prefix, sys.executable, '-m', 'tire_traction.cli', 'play',
                          _bag(tmp_path, n), '--wait-subscribers', '1', *args], env=_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if not ros.spin_until(lambda: got or p.poll() is not None, 60.0) or not got:
        p.kill()
        out, err = p.communicate()
        pytest.fail(f'the player published nothing: {p.returncode} {out} {err}')
    return p, got


def _stopped(p, t_signal):
    try:
        out, err = p.communicate(timeout=STOP_WITHIN_S + 30)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        pytest.fail(f'the player ignored the signal: {err}')
    return out, err, time.monotonic() - t_signal


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_signal_while_sleeping_until_the_next_message(ros, tmp_path, sig):
    p, got = _start(ros, tmp_path, [], '--rate', '1e-9')
    time.sleep(3 * POLL_S)                 # well inside the sleep before message 2
    assert len(got) == 1 and p.poll() is None
    t = time.monotonic()
    p.send_signal(sig)                     # kill(pid, sig), as systemd / docker stop do
    out, err, dt = _stopped(p, t)
    assert p.returncode == 0, err
    assert 'Traceback' not in err and 'error' not in err, err
    assert dt < STOP_WITHIN_S, dt
    assert 'published 1 messages' in out and f'stopped by {sig.name}' in out, out


def test_signal_while_publishing_as_fast_as_it_can(ros, tmp_path):
    """SIGTERM in the middle of a loop of ``--rate max``: the bag of 2000 messages takes
    0.4 s at the 5000 msg/s pacing, so the signal comes while messages are published (with
    the 50-message bag each loop ended in the acknowledgement wait, ~3 s of Fast DDS
    heartbeats, where the signal most often came)."""
    p, got = _start(ros, tmp_path, [], '--rate', 'max', '--loop', n=2000)
    assert ros.spin_until(lambda: len(got) > 200, 20.0)      # well into the publishing
    assert p.poll() is None
    t = time.monotonic()
    p.send_signal(signal.SIGTERM)
    out, err, dt = _stopped(p, t)
    assert p.returncode == 0 and 'Traceback' not in err and 'RCLError' not in err, err
    assert dt < STOP_WITHIN_S, dt
    assert 'stopped by SIGTERM' in out, out


def test_coreutils_timeout_stops_a_sleeping_player(ros, tmp_path):
    """``timeout 10 tire-traction play BAG --rate 1e-9`` (the issue: it ran 651 s under
    ``timeout 60``): ``timeout`` sends SIGTERM after 10 s -- while the player sleeps until its
    second message, or, on a machine so loaded that it has not started playing by then,
    earlier; either way it stops at once.  With ``--preserve-status`` the exit status is the
    player's own."""
    node = ros.node('sink')
    got = []
    node.create_subscription(TwistStamped, '/ground_speed', got.append, QoSProfile(depth=1000),
                             raw=True)
    t0 = time.monotonic()
    p = subprocess.Popen(['timeout', '--preserve-status', '-s', 'TERM', '10', sys.executable,
                          '-m', 'tire_traction.cli', 'play', _bag(tmp_path),
                          '--wait-subscribers', '1', '--rate', '1e-9'], env=_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ros.spin_until(lambda: p.poll() is not None, 10 + STOP_WITHIN_S + 30)
    out, err, dt = _stopped(p, t0)
    assert p.returncode == 0, err
    assert 'Traceback' not in err, err
    assert dt < 10 + STOP_WITHIN_S, dt
    assert 'stopped by SIGTERM' in out, out
    assert len(got) <= 1                 # the second message is due in ~300 years


def test_play_imports_no_scipy_before_it_can_take_a_signal():
    """``tire-traction play`` is what systemd, ``timeout`` and launch stop: until its SIGTERM
    handler is installed the default action kills it (exit 143, the temporary state left).
    Importing scipy.stats (the Pw95CI's Student t, ~1 s of import on this machine) through
    cli.common -> analysis.metrics delayed that by ~2 s under load; the t is imported where
    a confidence interval is computed.  The player's module imports no scipy."""
    code = ('import sys, tire_traction.cli.play, tire_traction.cli.common; '
            'print(sorted(m for m in sys.modules if m == "scipy" or m.startswith("scipy.")))')
    out = subprocess.run([sys.executable, '-c', code], env=_env(), capture_output=True,
                         text=True, timeout=120, check=True).stdout
    assert out.strip() == '[]', out
