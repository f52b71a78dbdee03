"""A plain rclpy process that publishes a bag's messages (read with rosbags, not with the
package) as their raw recorded bytes, in log-time order, to reliable subscribers:

    python test/helpers/bag_publisher.py BAG [MSGS_PER_S] [--follow TOPIC]

Waits until every topic has a subscriber, publishes, waits for every message to be
acknowledged, prints the count per topic as JSON, exits.

``--follow TOPIC`` (a stamped output of the subscriber, e.g. the estimator's ``~/slip``):
flow control.  A reliable KEEP_LAST reader loses what it has not taken when more than its
depth is queued, and an executor that falls behind takes the three topics unevenly; so a
message logged at t is not published before an output stamped at least t - LEAD_S has come
back.  Where the outputs pause (a stretch of the bag without any: a stop), LEAD_S more of
the bag is published after STALL_S of no progress.  On a machine that keeps up this never
waits; on a loaded one it slows the publisher to the subscriber's pace.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader

LEAD_S = 2.0          # [s of log time] how far the messages may run ahead of the outputs
STALL_S = 0.5         # [s] no new output this long: LEAD_S more is granted
DEADLINE_S = 100.0    # [s] the whole publication, flow control included


def _cls(msgtype):
    pkg, kind, name = msgtype.split('/')
    return getattr(__import__(f'{pkg}.{kind}', fromlist=[name]), name)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument('bag', type=Path)
    ap.add_argument('rate', type=float, nargs='?', default=3000.0, help='[msg/s]')
    ap.add_argument('--follow', metavar='TOPIC',
                    help='a stamped output (geometry_msgs/Vector3Stamped) to pace by')
    a = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node('bag_publisher')
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                     reliability=ReliabilityPolicy.RELIABLE)
    newest = [-1 << 62]
    if a.follow:
        from geometry_msgs.msg import Vector3Stamped

        def on_output(msg):
            t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if t > newest[0]:
                newest[0] = t
        node.create_subscription(Vector3Stamped, a.follow, on_output,
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    lead, stall = int(LEAD_S * 1e9), STALL_S
    counts, waited = {}, 0.0
    deadline = time.monotonic() + DEADLINE_S
    with AnyReader([a.bag]) as reader:
        pubs = {c.topic: node.create_publisher(_cls(c.msgtype), c.topic, qos)
                for c in reader.connections}
        end = time.monotonic() + 30
        while not (all(p.get_subscription_count() >= 1 for p in pubs.values())
                   and (not a.follow or node.count_publishers(a.follow) >= 1)):
            if time.monotonic() > end:
                print('no subscriber', file=sys.stderr)
                return 1
            time.sleep(0.01)
        time.sleep(0.5)          # let the subscriber's side of discovery settle
        t0 = time.monotonic()
        n = 0
        granted = -1 << 62       # log time published without waiting (after a stall)
        for conn, t, raw in reader.messages():
            if a.follow and t > newest[0] + lead and t > granted:
                w0 = last = time.monotonic()
                seen = newest[0]
                while t > newest[0] + lead:
                    rclpy.spin_once(node, timeout_sec=0.005)
                    now = time.monotonic()
                    if newest[0] != seen:
                        seen, last = newest[0], now
                    elif now - last > stall:
                        granted = t + lead
                        break
                    if now > deadline:
                        print('flow control: the outputs stopped', file=sys.stderr)
                        return 1
                waited += time.monotonic() - w0
                t0 += time.monotonic() - w0          # the rate counts publishing time only
            pubs[conn.topic].publish(bytes(raw))
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            n += 1
            delay = t0 + n / a.rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if a.follow and n % 256 == 0:
                rclpy.spin_once(node, timeout_sec=0.0)   # take the outputs as they come
        for p in pubs.values():
            p.wait_for_all_acked(Duration(seconds=10))
    print(json.dumps(counts))
    print(f'flow control waited {waited:.2f} s', file=sys.stderr)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
