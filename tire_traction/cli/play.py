"""``tire-traction play BAG`` / ``ros2 run tire_traction play``: the bag player's options
(the node is :mod:`tire_traction.playback.player`)."""

from __future__ import annotations

import argparse
import sys
from typing import List

from .common import strip_ros_args

__all__ = ['main']


def parse(argv: List[str]) -> argparse.Namespace:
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
    a = p.parse_args(argv)
    if str(a.rate).lower() == 'max':
        a.rate = 0.0
    else:
        try:
            a.rate = float(a.rate)
        except ValueError:
            p.error(f"--rate: {a.rate!r} is not a number or 'max'")
        if not a.rate >= 0.0:
            p.error('--rate must be >= 0')
    if a.qos_depth < 1 or a.batch < 1:
        p.error('--qos-depth and --batch must be >= 1')
    if a.topics is not None:
        from ..analysis.runs import resolve_topic
        a.topics = list(dict.fromkeys(resolve_topic(t, a.namespace) for t in a.topics))
    return a


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    a = parse(strip_ros_args(argv))
    from ..playback.player import run
    return run(a, ['play'] + argv)


if __name__ == '__main__':
    sys.exit(main())
