"""The bag player node (``tire-traction play BAG`` / ``ros2 run tire_traction play``, whose
options are :mod:`tire_traction.cli.play`): publish a bag's messages.

Publishes every message of a rosbag2 directory (MCAP or sqlite3) or a bare ``.mcap`` on its
recorded topic, as the recorded raw CDR bytes (serialized publish: nothing is decoded), in
log-time order with the recorded timing (log time) scaled by ``--rate`` (message k is
published ``(t_k - t_0) / rate`` seconds after the first). ``--rate 0`` or ``--rate max``
publishes as fast as a subscriber can take without loss: ignoring the recorded timing, at up
to ``--max-msgs-per-s`` (5000) messages/s in total, then waits for reliable subscribers to
acknowledge (``Publisher.wait_for_all_acked``, bounded).
``--clock`` also publishes ``/clock`` (rosgraph_msgs/Clock) with the bag time, for nodes with
``use_sim_time:=true``. Reading is done by :mod:`tire_traction.bagio.reader`, so a truncated
log (writer killed) plays up to its last readable message, and a rosbag2 file- or
message-compressed bag plays its decompressed CDR.

What cannot be published is skipped, said in a warning, and the rest is played: a topic whose
type is not installed here (``/tf`` without ``tf2_msgs``) or is no ROS 2 message type name, a
topic not serialized as CDR, a topic whose first message does not deserialize as its type
(bytes that are no CDR of it are never published).  Type names are matched in any spelling
(``pkg/Type``, ``pkg/msg/Type``, ``pkg::msg::dds_::Type_``).  Nothing playable: exit 2.

Publishers are reliable, keep-last ``--qos-depth`` (1000): compatible with both reliable and
best-effort (sensor-data) subscribers.

SIGINT and SIGTERM (a terminal, systemd, ``docker stop``, ``timeout``) stop the playing as
the estimator node stops (:class:`StopSignals`, rclpy's own handlers off): the flag is looked
at every 16 messages and at least every :data:`POLL_S` while waiting for the next message's
time (``--rate 1e-9`` included) or for subscribers; the node is destroyed, rclpy shut down,
exit 0, no traceback.  A second signal during that shutdown is ignored.
"""

from __future__ import annotations

import importlib
import signal
import sys
import time
from typing import Callable, Dict, List, Optional

NODE_NAME = 'tire_traction_play'
#: the longest the player sleeps between two looks at the stop flag [s]
POLL_S = 0.05


class StopSignals:
    """SIGINT and SIGTERM set a flag instead of raising (``with StopSignals() as stop:``;
    ``stop()`` is true once one came, ``stop.signum`` names it).  On exit the previous
    handlers come back, or, after a signal, both stay ignored until the process ends (a
    second signal during the shutdown is harmless; see :mod:`tire_traction.estimator.main`
    for why not the default handler).  ``nested``: the player runs inside another command
    (the demo), so after a signal the previous handlers come back and the signal is raised
    again for them."""

    def __init__(self, nested: bool = False):
        self.signum: Optional[int] = None
        self.nested = nested
        self._prev: Dict[int, object] = {}

    def _on(self, signum, frame) -> None:
        self.signum = signum

    def __call__(self) -> bool:
        return self.signum is not None

    def __enter__(self) -> 'StopSignals':
        self._prev = {s: signal.signal(s, self._on) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        ignore = self.signum is not None and not self.nested
        for s, h in self._prev.items():
            try:
                signal.signal(s, signal.SIG_IGN if ignore else h)
            except (TypeError, ValueError):
                pass
        if self.signum is not None and self.nested:
            signal.raise_signal(self.signum)


def _signal_name(stop) -> str:
    signum = getattr(stop, 'signum', None)
    return signal.Signals(signum).name if signum else 'request'


def _wait_until(target: float, ok: Callable[[], bool]) -> bool:
    """Sleep until ``time.monotonic()`` reaches ``target``, looking at ``ok()`` at least
    every :data:`POLL_S`; False when ``ok()`` turned false first."""
    while True:
        delay = target - time.monotonic()
        if delay <= 0.0:
            return True
        if not ok():
            return False
        time.sleep(min(delay, POLL_S))


def message_class(msgtype: str):
    """The rclpy message class of a type name in any spelling ('pkg/msg/Type',
    'pkg/Type', 'pkg::msg::dds_::Type_'); LookupError naming why when there is none here."""
    from tire_traction.signals import normalize_type
    name = normalize_type(msgtype)
    parts = name.split('/')
    if len(parts) != 3 or not all(p.isidentifier() for p in parts):
        raise LookupError(f'{msgtype!r} is not a ROS 2 message type name')
    pkg, kind, cls = parts
    try:
        module = importlib.import_module(f'{pkg}.{kind}')
    except ImportError as exc:
        raise LookupError(f'type {name} is not installed here ({exc})') from None
    try:
        return getattr(module, cls)
    except AttributeError:
        raise LookupError(f'type {name} is not installed here (no {cls} in {pkg}.{kind})') \
            from None


class Player:
    """Publishes a bag through ``node``; used by :func:`run` and the demo.

    ``topics``: absolute names of the topics to play (None: every topic).  After
    construction ``pubs`` holds the playable topics, ``skipped`` {topic: why} the others
    and ``warnings`` says so."""

    def __init__(self, node, bag_path: str, *, rate: float = 1.0, clock: bool = False,
                 topics: Optional[List[str]] = None, qos_depth: int = 1000, batch: int = 200,
                 max_msgs_per_s: float = 5000.0):
        from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
        from tire_traction.bagio import BagError, BagReader
        self.node = node
        self.bag_path = bag_path
        self.rate = rate
        self.clock = clock
        self.topics = topics
        self.batch = batch
        self.max_msgs_per_s = float(max_msgs_per_s)
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=qos_depth,
                              reliability=ReliabilityPolicy.RELIABLE)
        self.pubs: Dict[str, object] = {}
        self.counts: Dict[str, int] = {}
        self.skipped: Dict[str, str] = {}
        self.warnings: List[str] = []
        self._classes: Dict[str, type] = {}
        self._checked: set = set()
        self._clock_pub = None
        with BagReader(bag_path) as bag:
            infos = dict(bag.topics)
            self._warn_all(bag.warnings)
        missing = [t for t in (topics or []) if t not in infos]
        if missing:
            raise BagError(f'{bag_path}: no topic {", ".join(missing)} (has: '
                           f'{", ".join(sorted(infos))})')
        for topic, info in sorted(infos.items()):
            if topics is not None and topic not in topics:
                continue
            if info.serialization_format != 'cdr':
                self._skip(topic, f'serialized as {info.serialization_format!r}, not CDR')
                continue
            try:
                cls = message_class(info.msgtype)
            except LookupError as exc:
                self._skip(topic, str(exc))
                continue
            self._classes[topic] = cls
            self.pubs[topic] = node.create_publisher(cls, topic, self.qos)
            self.counts[topic] = 0
        if not self.pubs:
            raise BagError(f'{bag_path}: nothing to play: '
                           + ('; '.join(f'{t}: {why}' for t, why in self.skipped.items())
                              or 'no topic'))
        if clock:
            from rosgraph_msgs.msg import Clock
            from rclpy.qos import QoSProfile as Q
            self._clock_pub = node.create_publisher(Clock, '/clock', Q(depth=100))
            self._Clock = Clock

    def _warn_all(self, warnings):
        self.warnings.extend(w for w in warnings if w not in self.warnings)

    def _skip(self, topic: str, why: str):
        self.skipped[topic] = why
        self._warn_all([f'{topic}: not played: {why}'])

    def wait_subscribers(self, n: int, timeout: float, ok=lambda: True) -> bool:
        """Wait until each publisher has >= n subscribers (True) or timeout or ``ok()``
        false (False)."""
        end = time.monotonic() + timeout
        while True:
            if all(p.get_subscription_count() >= n for p in self.pubs.values()):
                return True
            if time.monotonic() > end or not ok():
                return False
            time.sleep(0.01)

    def _ack(self, timeout_s: float = 5.0) -> None:
        from rclpy.duration import Duration
        for topic, p in self.pubs.items():
            if not p.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9))):
                self._warn_all([f'{topic}: not all messages acknowledged within {timeout_s} s'])

    def _first_ok(self, topic: str, data: bytes) -> bool:
        """Whether the first message of ``topic`` deserializes as its type (else the topic
        is dropped: its bytes are not CDR of that type)."""
        from rclpy.serialization import deserialize_message
        self._checked.add(topic)
        try:
            deserialize_message(data, self._classes[topic])
        except Exception as exc:
            self.pubs.pop(topic, None)
            self._skip(topic, f'its first message does not deserialize as '
                              f'{self._classes[topic].__name__} ({type(exc).__name__}: '
                              f'{str(exc)[:60]})')
            return False
        return True

    def play_once(self, time_offset_ns: int = 0, ok=lambda: True) -> int:
        """Play the bag once; returns the bag duration [ns] (for loop offsets)."""
        from tire_traction.bagio import BagReader
        pubs = self.pubs
        rate = self.rate
        first = None
        last_t = 0
        last_clock = None
        n = 0
        t_wall0 = time.monotonic()
        with BagReader(self.bag_path) as bag:
            for m in bag.messages(list(pubs)):
                pub = pubs.get(m.topic)
                if pub is None:
                    continue
                if m.topic not in self._checked and not self._first_ok(m.topic, m.data):
                    continue
                t = m.log_time_ns
                if first is None:
                    first = t
                    t_wall0 = time.monotonic()
                if rate > 0.0 and not _wait_until(t_wall0 + (t - first) / 1e9 / rate, ok):
                    break
                if self._clock_pub is not None and (last_clock is None
                                                    or t - last_clock >= 1_000_000):
                    c = self._Clock()
                    ct = t + time_offset_ns
                    c.clock.sec, c.clock.nanosec = divmod(ct, 1_000_000_000)
                    self._clock_pub.publish(c)
                    last_clock = t
                pub.publish(m.data)
                self.counts[m.topic] += 1
                n += 1
                if t > last_t:
                    last_t = t
                if not n & 15 and not ok():
                    break
                if rate == 0.0:
                    # 'max': paced at max_msgs_per_s so a Python subscriber keeps up (per-batch
                    # wait_for_all_acked stalls for Fast DDS heartbeat periods: measured)
                    if not _wait_until(t_wall0 + n / self.max_msgs_per_s, ok):
                        break
            self._warn_all(bag.warnings)
        if ok():
            self._ack()
        return 0 if first is None else last_t - first + 1


def run(a, argv: List[str], stop: Callable[[], bool] = lambda: False) -> int:
    """Play with the options ``a`` of :mod:`tire_traction.cli.play`; ``argv`` carries the
    ROS arguments (``--ros-args ...``) for ``rclpy.init``; ``stop()`` true (a
    :class:`StopSignals` flag) ends the playing.  Exit code 0 (also when stopped; what could
    not be played is said in warnings), or 2 (bad bag, nothing playable)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    from tire_traction.bagio import BagError
    rclpy.init(args=['play'] + argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    rc = 0
    try:
        node = rclpy.create_node(NODE_NAME)

        def ok():
            return not stop() and rclpy.ok(context=node.context)
        player = Player(node, a.bag, rate=a.rate, clock=a.clock, topics=a.topics,
                        qos_depth=a.qos_depth, batch=a.batch, max_msgs_per_s=a.max_msgs_per_s)
        for w in player.warnings:
            print(f'play: warning: {w}', file=sys.stderr)
        shown = len(player.warnings)
        if a.wait_subscribers > 0 and not player.wait_subscribers(
                a.wait_subscribers, a.wait_timeout, ok) and ok():
            print(f'play: warning: not every topic has {a.wait_subscribers} subscriber(s) after '
                  f'{a.wait_timeout} s; playing anyway', file=sys.stderr)
        t0 = time.monotonic()
        offset = 0
        while ok():
            offset += player.play_once(offset, ok=ok)
            if not a.loop:
                break
        for w in player.warnings[shown:]:
            print(f'play: warning: {w}', file=sys.stderr)
        if not a.quiet:
            total = sum(player.counts.values())
            dt = time.monotonic() - t0
            print(f'play: published {total} messages in {dt:.2f} s ('
                  + ', '.join(f'{k}: {v}' for k, v in player.counts.items()) + ')'
                  + (f'; not played: {", ".join(player.skipped)}' if player.skipped else '')
                  + (f'; stopped by {_signal_name(stop)}' if stop() else ''))
    except BagError as exc:
        for w in exc.warnings:
            print(f'play: warning: {w}', file=sys.stderr)
        print(f'play: error: {exc}', file=sys.stderr)
        rc = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
