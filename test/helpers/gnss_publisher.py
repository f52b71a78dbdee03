"""A plain rclpy process publishing what a GNSS-equipped tractor's drivers publish, built
with rclpy's own message classes (serialised by rclpy, not by the package):

    python test/helpers/gnss_publisher.py SECONDS [MSGS_PER_S]

``/wheel_speed`` JointState (joint ``wheel``, with effort) and ``/drawbar_force``
WrenchStamped at 50 Hz; ``/fix`` NavSatFix and ``/fix_velocity`` TwistWithCovarianceStamped
(ENU, driving west at 1.6 m/s with 15 % slip) at 10 Hz, the fixes stamped 40 ms after the
velocity; fixes 30-34 have status -1 and latitude = longitude = 0.  Reliable, depth 5000;
waits for a subscriber on every topic, publishes in stamp order, waits for the
acknowledgements, prints the count per topic as JSON."""
import json
import math
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

S = 1_000_000_000
T0 = 1_700_000_000 * S
LAT0, LON0 = 48.05, 11.34
NO_FIX = range(30, 35)


def main():
    from geometry_msgs.msg import TwistWithCovarianceStamped, WrenchStamped
    from sensor_msgs.msg import JointState, NavSatFix, NavSatStatus
    seconds = float(sys.argv[1])
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 2000.0
    rclpy.init()
    node = rclpy.create_node('gnss_publisher')
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                     reliability=ReliabilityPolicy.RELIABLE)
    pubs = {'/wheel_speed': node.create_publisher(JointState, '/wheel_speed', qos),
            '/drawbar_force': node.create_publisher(WrenchStamped, '/drawbar_force', qos),
            '/fix': node.create_publisher(NavSatFix, '/fix', qos),
            '/fix_velocity': node.create_publisher(TwistWithCovarianceStamped,
                                                   '/fix_velocity', qos)}
    speed, slip, r = 1.6, 0.15, 0.79
    ve = -speed                          # west

    def stamp(msg, t, frame):
        msg.header.stamp.sec, msg.header.stamp.nanosec = t // S, t % S
        msg.header.frame_id = frame
        return msg
    events = []
    for i in range(int(seconds * 50)):
        t = T0 + i * S // 50
        js = stamp(JointState(), t, 'base_link')
        js.name = ['wheel']
        js.position = [0.0]
        js.velocity = [speed / (r * (1 - slip)) * (1 + 0.001 * math.sin(i))]
        js.effort = [4000.0]
        events.append((t, '/wheel_speed', js))
        w = stamp(WrenchStamped(), t + 7_000_000, 'load_cell')
        w.wrench.force.x = 3000.0 + 20.0 * math.sin(0.3 * i)
        events.append((t + 7_000_000, '/drawbar_force', w))
    for i in range(int(seconds * 10)):
        t = T0 + i * S // 10
        v = stamp(TwistWithCovarianceStamped(), t, 'gnss')
        v.twist.twist.linear.x, v.twist.twist.linear.y = ve, 0.0
        events.append((t, '/fix_velocity', v))
        tf = t + 40_000_000
        f = stamp(NavSatFix(), tf, 'gnss')
        bad = i in NO_FIX
        f.status.status = NavSatStatus.STATUS_NO_FIX if bad else NavSatStatus.STATUS_GBAS_FIX
        f.status.service = NavSatStatus.SERVICE_GPS
        e = ve * (tf - T0) / S
        f.latitude = 0.0 if bad else LAT0
        f.longitude = 0.0 if bad else LON0 + math.degrees(
            e / (6_371_000.0 * math.cos(math.radians(LAT0))))
        f.altitude = 500.0
        f.position_covariance = [4e-4, 0, 0, 0, 4e-4, 0, 0, 0, 2.5e-3]
        f.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
        events.append((tf, '/fix', f))
    events.sort(key=lambda e: e[0])
    end = time.monotonic() + 30
    while not all(p.get_subscription_count() >= 1 for p in pubs.values()):
        if time.monotonic() > end:
            print('no subscriber', file=sys.stderr)
            return 1
        time.sleep(0.01)
    time.sleep(0.5)
    counts = {}
    t0 = time.monotonic()
    for n, (_t, topic, msg) in enumerate(events, 1):
        pubs[topic].publish(msg)
        counts[topic] = counts.get(topic, 0) + 1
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
