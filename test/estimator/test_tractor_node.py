"""The live node in tractor mode (in-process rig): the vehicle parameters declared (unset
ones "not set"), a 4-joint JointState in, the tractor's outputs on ~/predicted_drawbar_pull,
~/predicted_tractive_efficiency, ~/measured_tractive_efficiency, ~/axle/front|rear/...,
the vehicle diagnostics, a live change of an axle load, everything in the MCAP log."""
import pytest

pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from helpers.rig import stamp, twist, wrench
from tire_traction.config import build_tractor, defaults
from tire_traction.errors import ConfigurationError
from tire_traction.estimator.node import TractionEstimator

NS = '/tire_traction_estimator/'
JOINTS = ('front_left', 'front_right', 'rear_left', 'rear_right')
VEHICLE = {'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.5, 'vehicle.hitch_height_m': 0.45,
           'vehicle.front_lead': 0.02, 'axle.front.static_load_kn': 18.0,
           'axle.front.driven': True, 'axle.front.joints': ['front_left', 'front_right'],
           'axle.front.rolling_radius_m': 0.6, 'axle.front.tyre.outer_diameter_m': 1.24,
           'axle.front.tyre.section_height_m': 0.30, 'axle.rear.static_load_kn': 26.0,
           'axle.rear.joints': ['rear_left', 'rear_right'], 'axle.rear.rolling_radius_m': 0.79}
TOPICS = {'slip': Vector3Stamped, 'predicted_net_traction': WrenchStamped,
          'measured_net_traction': WrenchStamped, 'predicted_drawbar_pull': WrenchStamped,
          'predicted_tractive_efficiency': Vector3Stamped,
          'measured_tractive_efficiency': Vector3Stamped, 'axle/front/slip': Vector3Stamped,
          'axle/rear/slip': Vector3Stamped, 'axle/front/predicted_net_traction': WrenchStamped,
          'axle/rear/predicted_net_traction': WrenchStamped}


class TractorRig:
    def __init__(self, ros, tmp_path, **params):
        ov = {'log_dir': str(tmp_path / 'logs'), 'qos_reliability': 'reliable',
              'qos_depth': 200, **VEHICLE, **params}
        self.ros = ros
        self.est = ros.add(TractionEstimator(
            context=ros.context, parameter_overrides=[Parameter(k, value=v)
                                                      for k, v in ov.items()]))
        self.node = ros.node('tractor_rig')
        qos = QoSProfile(depth=200)
        self.pw = self.node.create_publisher(JointState, '/wheel_speed', qos)
        self.pg = self.node.create_publisher(TwistStamped, '/ground_speed', qos)
        self.pf = self.node.create_publisher(WrenchStamped, '/drawbar_force', qos)
        self.got = {k: [] for k in TOPICS}
        for k, typ in TOPICS.items():
            self.node.create_subscription(typ, NS + k, self.got[k].append, qos)
        self.diag = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append, 10)
        assert ros.spin_until(lambda: all(p.get_subscription_count() >= 1
                                          for p in (self.pw, self.pg, self.pf))
                              and all(self.node.count_publishers(NS + k) >= 1 for k in TOPICS),
                              10.0)

    def send(self, t_ns, omegas, v, f, torques=None):
        m = stamp(JointState(), t_ns)
        m.name = list(JOINTS)
        m.velocity = [float(x) for x in omegas]
        if torques is not None:
            m.effort = [float(x) for x in torques]
        n0 = self.est.core.pairs
        self.pw.publish(m)
        self.pg.publish(twist(t_ns, v))
        self.pf.publish(wrench(t_ns, f))
        assert self.ros.spin_until(lambda: self.est.core.pairs > n0, 5.0)

    def wait(self, key, n, timeout=5.0):
        assert self.ros.spin_until(lambda: len(self.got[key]) >= n, timeout), \
            f'{key}: {len(self.got[key])} of {n}'


def test_tractor_outputs_on_their_topics(ros, tmp_path):
    rig = TractorRig(ros, tmp_path)
    om, tq = [3.0, 3.02, 2.45, 2.47], [900.0, 920.0, 1800.0, 1790.0]
    rig.send(1_000_000_000, om, 1.6, 9000.0, tq)
    for k in TOPICS:
        rig.wait(k, 1)
    sr = 1 - 1.6 / ((2.45 + 2.47) / 2 * 0.79)
    sf = 1 - 1.6 / ((3.0 + 3.02) / 2 * 0.6)
    assert rig.got['axle/rear/slip'][0].vector.x == pytest.approx(sr, abs=1e-12)
    assert rig.got['slip'][0].vector.x == pytest.approx(sr, abs=1e-12)
    assert rig.got['axle/front/slip'][0].vector.x == pytest.approx(sf, abs=1e-12)
    tm = build_tractor(defaults(), VEHICLE)
    r = tm.evaluate_one(rig.got['slip'][0].vector.x, rig.got['axle/front/slip'][0].vector.x,
                        9000.0)
    assert rig.got['predicted_drawbar_pull'][0].wrench.force.x == r[0]
    assert rig.got['predicted_tractive_efficiency'][0].vector.x == r[1]
    fr = rig.got['axle/front/predicted_net_traction'][0].wrench.force
    assert (fr.x, fr.z) == (r[3], r[4]) and fr.z == pytest.approx(18e3 - 9000 * 0.45 / 2.5)
    assert rig.got['axle/rear/predicted_net_traction'][0].wrench.force.z == r[6]
    assert rig.got['predicted_net_traction'][0].wrench.force.x == r[7]
    power = sum(a * b for a, b in zip(om, tq))
    assert rig.got['measured_tractive_efficiency'][0].vector.x == \
        pytest.approx(9000.0 * 1.6 / power, rel=1e-12)
    # diagnostics: the vehicle status
    arr = rig.est.diagnostics()
    st = {s.name.split(': ', 1)[1]: s for s in arr.status}
    vals = {kv.key: kv.value for kv in st['vehicle'].values}
    assert vals['kind'] == 'tractor' and int(vals['from_measured_pull']) == 1
    assert float(vals['front_load_n']) == pytest.approx(18e3 - 9000 * 0.45 / 2.5)
    # the log holds the tractor outputs too
    rig.est.close_log()
    from tire_traction.bagio import open_bag
    with open_bag(rig.est.log_path) as b:
        topics = set(b.topics)
    assert {NS + k for k in TOPICS} <= topics


def test_unset_parameters_are_declared_not_set_and_settable_live(ros, tmp_path):
    rig = TractorRig(ros, tmp_path)
    with pytest.raises(ParameterUninitializedException):
        _ = rig.est.get_parameter('axle.rear.tyre.outer_diameter_m').value
    assert rig.est.get_parameter('axle.front.tyre.outer_diameter_m').value == 1.24
    assert rig.est.get_parameter('axle.rear.joints').value == ['rear_left', 'rear_right']
    g0 = rig.est.core.model_generation
    r = rig.est.set_parameters([Parameter('axle.front.static_load_kn', value=20)])  # int ok
    assert r[0].successful, r[0].reason
    assert rig.est.core.model_generation == g0 + 1
    assert rig.est.core.tractor.vehicle.front.static_load == 20e3
    r = rig.est.set_parameters([Parameter('axle.rear.tyre.section_width_m', value=0.4)])
    assert r[0].successful
    assert rig.est.core.tractor.si['rear'].section_width == 0.4
    r = rig.est.set_parameters([Parameter('axle.rear.joints', value=['a', 'b'])])
    assert not r[0].successful                                  # read-only
    r = rig.est.set_parameters([Parameter('axle.front.wheels', value=12)])
    assert not r[0].successful                                  # out of range
    om = [3.0, 3.02, 2.45, 2.47]
    rig.send(2_000_000_000, om, 1.6, 9000.0)
    rig.wait('axle/front/predicted_net_traction', 1)
    z = rig.got['axle/front/predicted_net_traction'][0].wrench.force.z
    assert z == pytest.approx(20e3 - 9000 * 0.45 / 2.5)


def test_single_wheel_node_has_no_tractor_topics(ros, tmp_path):
    est = ros.add(TractionEstimator(context=ros.context, parameter_overrides=[
        Parameter('log_enabled', value=False)]))
    names = {n for n, _ in est.get_publisher_names_and_types_by_node(
        est.get_name(), est.get_namespace())}
    assert NS + 'predicted_net_traction' in names
    assert not any('/axle/' in n or 'drawbar_pull' in n for n in names)
    assert est.get_parameter('vehicle.kind').value == 'single_wheel'


def test_tractor_without_rear_joints_refuses_to_start(ros, tmp_path):
    with pytest.raises(ConfigurationError, match='axle.rear.joints'):
        TractionEstimator(context=ros.context, parameter_overrides=[
            Parameter('log_enabled', value=False), Parameter('vehicle.kind', value='tractor')])
