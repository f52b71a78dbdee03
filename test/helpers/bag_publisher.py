"""A plain rclpy process that publishes a bag's messages (read with rosbags, not with the
package) as their raw recorded bytes, in log-time order, to reliable subscribers:

    python test/helpers/bag_publisher.py BAG [MSGS_PER_S]

Waits until every topic has a subscriber, publishes, waits for every message to be
acknowledged, prints the count per topic as JSON, exits.
"""
import json
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader


def _cls(msgtype):
    pkg, kind, name = msgtype.split('/')
    return getattr(__import__(f'{pkg}.{kind}', fromlist=[name]), name)


def main():
    bag = Path(sys.argv[1])
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 3000.0
    rclpy.init()
    node = rclpy.create_node('bag_publisher')
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                     reliability=ReliabilityPolicy.RELIABLE)
    counts = {}
    with AnyReader([bag]) as reader:
        pubs = {c.topic: node.create_publisher(_cls(c.msgtype), c.topic, qos)
                for c in reader.connections}
        end = time.monotonic() + 30
        while not all(p.get_subscription_count() >= 1 for p in pubs.values()):
            if time.monotonic() > end:
                print('no subscriber', file=sys.stderr)
                return 1
            time.sleep(0.01)
        time.sleep(0.5)          # let the subscriber's side of discovery settle
        t0 = time.monotonic()
        n = 0
        for conn, _t, raw in reader.messages():
            pubs[conn.topic].publish(bytes(raw))
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            n += 1
            delay = t0 + n / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        for p in pubs.values():
            p.wait_for_all_acked(Duration(seconds=10))
    print(json.dumps(counts))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
