"""``tire-traction play BAG`` / ``ros2 run tire_traction play``: the bag player's options
(the node is :mod:`tire_traction.playback.player`)."""

from __future__ import annotations

import argparse
import math
import sys
from typing import List

from .common import error, strip_ros_args

__all__ = ['main']


class OptionError(ValueError):
    """An option value outside its range (one line: the option, the value, the range)."""


def _float(text):
    try:
        return float(text)
    except ValueError:
        return None


def parse(argv: List[str]) -> argparse.Namespace:
    """The options; :class:`OptionError` for a value outside its range."""
    p = argparse.ArgumentParser(
        prog='play', description='Publish the messages of a rosbag2 directory or .mcap file on '
        'their topics with their recorded timing (tire_traction bag player; no ros2cli needed).')
    p.add_argument('bag', help='rosbag2 directory, .mcap or .db3 file')
    p.add_argument('--rate', default='1.0',
                   help="playback rate factor (default 1.0); 0 or 'max' = as fast as possible "
                        'without losing messages to reliable subscribers')
    p.add_argument('--clock', action='store_true', help='also publish /clock with the bag time')
    p.add_argument('--loop', action='store_true', help='play again and again until interrupted')
    p.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                   help='only these topics (default: all); relative names are resolved in '
                        '--namespace')
    p.add_argument('--namespace', default='', metavar='NS',
                   help="namespace of relative --topics names (default: none, i.e. '/')")
    p.add_argument('--qos-depth', type=int, default=1000,
                   help='publisher history depth (reliable, keep last; default 1000)')
    p.add_argument('--batch', type=int, default=200, help=argparse.SUPPRESS)
    p.add_argument('--max-msgs-per-s', type=float, default=5000.0,
                   help='at --rate max: total publish rate cap [msg/s] (default 5000, what an '
                        'rclpy subscriber takes without loss)')
    p.add_argument('--wait-subscribers', type=int, default=0, metavar='N',
                   help='before playing, wait until every topic has at least N subscribers')
    p.add_argument('--wait-timeout', type=float, default=10.0,
                   help='seconds to wait for --wait-subscribers (default 10)')
    p.add_argument('--quiet', action='store_true', help='no summary line')

    def refuse(message):          # argparse's own errors (a value that is no number, ...)
        raise OptionError(message)
    p.error = refuse
    a = p.parse_args(argv)
    raw, a.rate = a.rate, 0.0 if str(a.rate).lower() == 'max' else _float(a.rate)
    checks = (
        ('--rate', raw, a.rate is not None and 0.0 <= a.rate < math.inf,
         "a finite number >= 0 or 'max' (0 = max)"),
        ('--qos-depth', a.qos_depth, 1 <= a.qos_depth <= 5000,
         'an integer in [1, 5000] (Fast DDS keeps at most 5000)'),
        ('--batch', a.batch, a.batch >= 1, 'an integer >= 1'),
        ('--max-msgs-per-s', a.max_msgs_per_s, 0.0 < a.max_msgs_per_s < math.inf,
         'a finite number > 0 [msg/s]'),
        ('--wait-subscribers', a.wait_subscribers, a.wait_subscribers >= 0, 'an integer >= 0'),
        ('--wait-timeout', a.wait_timeout, 0.0 <= a.wait_timeout < math.inf,
         'a finite number >= 0 [s]'))
    for option, value, ok, what in checks:
        if not ok:
            raise OptionError(f'{option}: {str(value)!r} is not {what}')
    if a.topics is not None:
        from ..analysis.runs import resolve_topic
        a.topics = list(dict.fromkeys(resolve_topic(t, a.namespace) for t in a.topics))
    return a


def main(argv=None, nested: bool = False) -> int:
    """Play; 0 when done or stopped by SIGINT / SIGTERM (handled from the start, as the
    estimator node does), 2 on a bad option (one line naming it and its range) or bag.
    ``nested``: called by another command (the demo), which gets the signal after the
    player has stopped."""
    from ..playback.player import StopSignals, run
    with StopSignals(nested) as stop:
        argv = list(sys.argv[1:] if argv is None else argv)
        try:
            a = parse(strip_ros_args(argv))
        except OptionError as exc:
            return error('play', exc)
        if stop():
            return 0
        return run(a, ['play'] + argv, stop)


if __name__ == '__main__':
    sys.exit(main())
