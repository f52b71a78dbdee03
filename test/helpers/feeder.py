"""A plain rclpy process that publishes the estimator's three inputs at a fixed rate, with
stamps from the system clock, until it is stopped: what a real tractor's drivers do.

    python test/helpers/feeder.py RATE_HZ [SECONDS]
"""
import signal
import sys
import time

import rclpy
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState


def main():
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *a: stop.append(1))
    rate = float(sys.argv[1])
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 3600.0
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('feeder')
    pw = node.create_publisher(JointState, 'wheel_speed', qos_profile_sensor_data)
    pg = node.create_publisher(TwistStamped, 'ground_speed', qos_profile_sensor_data)
    pf = node.create_publisher(WrenchStamped, 'drawbar_force', qos_profile_sensor_data)
    w = JointState()
    w.name = ['rear_left_wheel_joint']
    g, f = TwistStamped(), WrenchStamped()
    period = 1.0 / rate
    end = time.monotonic() + seconds
    nxt = time.monotonic()
    try:
        while time.monotonic() < end and not stop:
            t = time.time_ns()
            for m in (w, g, f):
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
            w.velocity = [2.0]
            g.twist.linear.x = 1.4
            f.wrench.force.x = 3000.0
            pw.publish(w)
            pg.publish(g)
            pf.publish(f)
            nxt += period
            time.sleep(max(0.0, nxt - time.monotonic()))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
