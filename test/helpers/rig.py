"""The estimator node's test rig: an in-process TractionEstimator, a node that publishes its
inputs with plain rclpy messages and collects its outputs, message builders (needs rclpy)."""
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from tire_traction import config as tparams
from tire_traction.analysis.slip import slip_ratio
from tire_traction.estimator.node import TractionEstimator

REPO = Path(__file__).resolve().parents[2]
NS = '/tire_traction_estimator/'
OUTPUTS = {'slip': Vector3Stamped, 'predicted_net_traction': WrenchStamped,
           'predicted_efficiency': Vector3Stamped, 'measured_net_traction': WrenchStamped,
           'measured_efficiency': Vector3Stamped}
R = 0.79


def stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    return msg


def joint_state(t_ns, omega, torque=None, names=('rear_left_wheel_joint',)):
    m = stamp(JointState(), t_ns)
    m.name = list(names)
    m.velocity = [float(omega)] * len(names)
    if torque is not None:
        m.effort = [float(torque)] * len(names)
    return m


def twist(t_ns, v):
    m = stamp(TwistStamped(), t_ns)
    m.twist.linear.x = float(v)
    return m


def wrench(t_ns, f):
    m = stamp(WrenchStamped(), t_ns)
    m.wrench.force.x = float(f)
    return m


class Rig:
    """Estimator + a test node publishing its inputs and collecting its outputs."""

    def __init__(self, ros, tmp_path, wheel_type=JointState, ground_type=TwistStamped, **params):
        overrides = {'log_dir': str(tmp_path / 'logs'), 'qos_reliability': 'reliable',
                     'qos_depth': 200}
        overrides.update(params)
        self.ros = ros
        self.est = ros.add(TractionEstimator(
            context=ros.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()]))
        self.node = ros.node('rig')
        qos = QoSProfile(depth=200)
        self.pw = self.node.create_publisher(wheel_type, '/wheel_speed', qos)
        self.pg = self.node.create_publisher(ground_type, '/ground_speed', qos)
        self.pf = self.node.create_publisher(WrenchStamped, '/drawbar_force', qos)
        self.got = {k: [] for k in OUTPUTS}
        for k, typ in OUTPUTS.items():
            self.node.create_subscription(typ, NS + k, self.got[k].append, qos)
        self.diag = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append, 10)
        assert ros.spin_until(self._connected, 60.0), 'no discovery between rig and estimator'

    def _connected(self):
        return (all(p.get_subscription_count() >= 1 for p in (self.pw, self.pg, self.pf))
                and all(self.node.count_publishers(NS + k) >= 1 for k in OUTPUTS))

    def pairs(self):
        return self.est.core.pairs

    def stats(self, key):
        return self.est.core.input_stats(key)

    def send(self, t_ns, omega, v, f=None, torque=None, wait=True):
        n0 = self.pairs()
        if self.pw.msg_type is JointState:
            self.pw.publish(joint_state(t_ns, omega, torque))
        else:
            self.pw.publish(twist(t_ns, omega))
        if self.pg.msg_type is Odometry:
            o = stamp(Odometry(), t_ns)
            o.twist.twist.linear.x = float(v)
            self.pg.publish(o)
        else:
            self.pg.publish(twist(t_ns, v))
        if f is not None:
            self.pf.publish(wrench(t_ns, f))
        if wait:
            assert self.ros.spin_until(lambda: self.pairs() > n0, 60.0)

    def wait_outputs(self, key, n, timeout=20.0):
        assert self.ros.spin_until(lambda: len(self.got[key]) >= n, timeout), \
            f'{key}: got {len(self.got[key])} of {n}'

    def latest_diag(self, name):
        for arr in reversed(self.diag):
            for st in arr.status:
                if st.name.endswith(name):
                    return st
        return None


def model(**changes):
    p = tparams.defaults()
    p.update(changes)
    return tparams.build_model(tparams.validate(p))


def first_prediction_is_the_models(rig):
    """Send one wheel/ground pair (wheel 2.0 rad/s, ground 1.4 m/s) and check the first published
    prediction is the default model's for that slip; returns the slip."""
    rig.send(1_000_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 1)
    s = slip_ratio(2.0, 1.4, R)[0]
    assert rig.got['predicted_net_traction'][0].wrench.force.x == model().predict_one(s)[0]
    return s


def type_name(cls):
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


