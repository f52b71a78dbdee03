"""A plain rclpy process that waits until the estimator's subscriptions match its three
publishers, then publishes N messages on each (reliable, keep-all up to N), stamped with the
system clock, waits for them to be acknowledged and prints what it sent as JSON:

    python test/helpers/matched_feeder.py N RATE_HZ [TIMEOUT_S]

{"matched_after_s": s since the process started, "stamps": {topic: [stamp ns, ...]}}.
Exit 1 (and a line on stderr) when no subscriber matched within TIMEOUT_S (default 60).
"""
import json
import sys
import time

T0 = time.monotonic()

import rclpy  # noqa: E402
from geometry_msgs.msg import TwistStamped, WrenchStamped  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402


def main():
    n, rate = int(sys.argv[1]), float(sys.argv[2])
    timeout = float(sys.argv[3]) if len(sys.argv) > 3 else 60.0
    rclpy.init()
    node = rclpy.create_node('matched_feeder')
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(n, 1),
                     reliability=ReliabilityPolicy.RELIABLE)
    pubs = {'/wheel_speed': node.create_publisher(JointState, '/wheel_speed', qos),
            '/ground_speed': node.create_publisher(TwistStamped, '/ground_speed', qos),
            '/drawbar_force': node.create_publisher(WrenchStamped, '/drawbar_force', qos)}
    while not all(p.get_subscription_count() >= 1 for p in pubs.values()):
        if time.monotonic() - T0 > timeout:
            print('no subscriber matched', file=sys.stderr)
            return 1
        time.sleep(0.001)
    matched = time.monotonic() - T0
    w = JointState()
    w.name = ['rear_left_wheel_joint']
    g, f = TwistStamped(), WrenchStamped()
    stamps = {t: [] for t in pubs}
    nxt = time.monotonic()
    for i in range(n):
        t = time.time_ns()
        for m in (w, g, f):
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
        w.velocity = [2.0 + 1e-3 * i]
        g.twist.linear.x = 1.4
        f.wrench.force.x = 3000.0 + i
        for topic, m in (('/wheel_speed', w), ('/ground_speed', g), ('/drawbar_force', f)):
            pubs[topic].publish(m)
            stamps[topic].append(t)
        nxt += 1.0 / rate
        time.sleep(max(0.0, nxt - time.monotonic()))
    for p in pubs.values():
        p.wait_for_all_acked(Duration(seconds=30))
    print(json.dumps({'matched_after_s': matched, 'stamps': stamps}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
