"""``tire-traction play BAG`` / ``ros2 run tire_traction play``: the bag player's options
(the node is :mod:`tire_traction.playback.player`)."""

from __future__ import annotations

import argparse
import math
import sys
from typing import List

from .common import ArgumentParser, Number, add_number, strip_ros_args

__all__ = ['main']


def _rate(text):
    """``--rate``: a finite number >= 0, or 'max' (= 0: as fast as subscribers take)."""
    if str(text).strip().lower() == 'max':
        return 0.0
    try:
        x = float(text)
    except ValueError:
        x = None
    if x is None or not 0.0 <= x < math.inf:
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number >= 0 or 'max'")
    return x


def parse(argv: List[str]) -> argparse.Namespace:
    """The options; a value outside its range is one line naming the option, the value and
    the range, exit 2 (:class:`~tire_traction.cli.common.ArgumentParser`,
    :class:`~tire_traction.cli.common.Number`)."""
    p = ArgumentParser(
        prog='play', description='Publish the messages of a rosbag2 directory or .mcap file on '
        'their topics with their recorded timing (tire_traction bag player; no ros2cli needed).')
    p.add_argument('bag', help='rosbag2 directory, .mcap or .db3 file')
    p.add_argument('--rate', type=_rate, default=1.0,
                   help="playback rate factor (default 1.0); 0 or 'max' = as fast as possible "
                        'without losing messages to reliable subscribers; a finite number >= 0')
    p.add_argument('--clock', action='store_true', help='also publish /clock with the bag time')
    p.add_argument('--loop', action='store_true', help='play again and again until interrupted')
    p.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                   help='only these topics (default: all); relative names are resolved in '
                        '--namespace')
    p.add_argument('--namespace', default='', metavar='NS',
                   help="namespace of relative --topics names (default: none, i.e. '/')")
    add_number(p, '--qos-depth', type=Number(int, 1, 5000), default=1000,
               help='publisher history depth (reliable, keep last; default 1000; Fast DDS '
                    'keeps at most 5000)')
    p.add_argument('--batch', type=Number(int, 1), default=200, help=argparse.SUPPRESS)
    add_number(p, '--max-msgs-per-s', type=Number(float, 0, lo_open=True, unit='msg/s'),
               default=5000.0, help='at --rate max: total publish rate cap (default 5000, what '
                                    'an rclpy subscriber takes without loss)')
    add_number(p, '--wait-subscribers', type=Number(int, 0), default=0, metavar='N',
               help='before playing, wait until every topic has at least N subscribers')
    add_number(p, '--wait-timeout', type=Number(float, 0, unit='s'), default=10.0,
               help='seconds to wait for --wait-subscribers (default 10)')
    p.add_argument('--quiet', action='store_true', help='no summary line')
    a = p.parse_args(argv)
    if a.topics is not None:
        from ..analysis.runs import resolve_topic
        a.topics = list(dict.fromkeys(resolve_topic(t, a.namespace) for t in a.topics))
    return a


def main(argv=None, nested: bool = False) -> int:
    """Play; 0 when done or stopped by SIGINT / SIGTERM (handled from the start, as the
    estimator node does), 2 on a bad option (one line naming it and its range: SystemExit
    from the parser) or bag.
    ``nested``: called by another command (the demo), which gets the signal after the
    player has stopped."""
    from ..playback.player import StopSignals, run
    with StopSignals(nested) as stop:
        argv = list(sys.argv[1:] if argv is None else argv)
        a = parse(strip_ros_args(argv))
        if stop():
            return 0
        return run(a, ['play'] + argv, stop)


if __name__ == '__main__':
    sys.exit(main())
