"""The ROS-free core in tractor mode (vehicle.kind: tractor): four wheel joints mapped to
axles, per-axle slips equal to those the wheel speeds imply, the tractor's predictions with
the measured or the predicted pull for the weight transfer, the measured tractive
efficiency, order independence, the bundled MFWD bag.  Messages are serialized by rosbags
(test/helpers/cdr.py)."""
import math
import random

import numpy as np
import pytest

from helpers import cdr
from helpers.core_run import CoreRun
from tire_traction.config import build_tractor, defaults
from tire_traction.errors import ConfigurationError
from tire_traction.estimator.outputs import OUTPUTS, outputs_for

S = 1_000_000_000
JOINTS = ('front_left', 'front_right', 'rear_left', 'rear_right')
RF, RR = 0.60, 0.79
VEHICLE = {'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.5, 'vehicle.hitch_height_m': 0.45,
           'vehicle.front_lead': 0.02, 'axle.front.static_load_kn': 18.0,
           'axle.front.driven': True, 'axle.front.joints': ['front_left', 'front_right'],
           'axle.front.rolling_radius_m': RF, 'axle.front.tyre.outer_diameter_m': 1.24,
           'axle.front.tyre.section_height_m': 0.30, 'axle.rear.static_load_kn': 26.0,
           'axle.rear.joints': ['rear_left', 'rear_right'], 'axle.rear.rolling_radius_m': RR}


class Run(CoreRun):
    def __init__(self, **params):
        super().__init__(params, OUTPUTS)

    def values(self, key):
        return [a[2:] for a in self.out[key]]


def wheel_speeds(t):
    """rad/s of front_left, front_right, rear_left, rear_right at t [s]: distinct per wheel."""
    return [3.2 + 0.1 * t, 3.26 + 0.1 * t, 2.5 + 0.05 * t, 2.52 + 0.05 * t]


def torques(t):
    return [900.0, 950.0, 1800.0 + 10 * t, 1750.0]


def streams(seconds=2.0, wheel_hz=50.0, ground_hz=20.0, force_hz=50.0, effort=True,
            speeds=wheel_speeds, v=lambda t: 1.6, f=lambda t: 9000.0 + 300 * t, t0=100 * S):
    """Stamps on a common 10 ms grid so the wheel sample at each ground stamp is exact."""
    out = []
    for kind, hz in (('w', wheel_hz), ('g', ground_hz), ('f', force_hz)):
        ev = []
        for i in range(int(seconds * hz)):
            ts = i / hz
            t = t0 + int(round(ts * 1e9))
            if kind == 'w':
                data = cdr.joint_state(t, speeds(ts), torques(ts) if effort else None,
                                       names=JOINTS)
            elif kind == 'g':
                data = cdr.twist(t, v(ts))
            else:
                data = cdr.wrench(t, f(ts))
            ev.append((kind, data, t + 2_000_000))
        out.append(ev)
    return out


def by_receipt(qs):
    return sorted((e for q in qs for e in q), key=lambda e: e[2])


def model_params():
    return defaults()


def tractor():
    return build_tractor(model_params(), VEHICLE)


def test_per_axle_slips_are_those_the_wheel_speeds_imply():
    """Rear slip = 1 - v / (mean(rear omega) r_rear) on ~/slip and ~/axle/rear/slip; front
    slip = 1 - v / (mean(front omega) r_front) on ~/axle/front/slip (measured front wheels,
    so not the lead rule); y = the axle's omega r, z = v."""
    run = Run(**VEHICLE).feed(by_receipt(streams()))
    assert len(run.out['slip']) == 40
    for (t, _rx, s, vr, v), (t2, _, sr, vr2, v2), (t3, _, sf, vf, v3) in zip(
            run.out['slip'], run.out['axle_rear_slip'], run.out['axle_front_slip']):
        ts = (t - 100 * S) / 1e9
        w = wheel_speeds(ts)
        wr = (w[2] + w[3]) / 2
        wf = (w[0] + w[1]) / 2
        assert t == t2 == t3
        assert s == pytest.approx(1 - 1.6 / (wr * RR), abs=1e-12)
        assert (sr, vr2, v2) == (s, vr, v)
        assert vr == pytest.approx(wr * RR, abs=1e-12)
        assert sf == pytest.approx(1 - 1.6 / (wf * RF), abs=1e-12)
        assert vf == pytest.approx(wf * RF, abs=1e-12) and v3 == 1.6
        # the lead rule would give another front slip: the measured one is used
        assert abs(sf - (1 - (1 - s) / 1.02)) > 1e-3


def test_predictions_are_the_tractors_with_the_measured_pull():
    """weight_transfer 'measured' (default): each prediction is the tractor at the rear and
    front slip of its stamp with the axle loads of the drawbar force at that stamp; the
    single-wheel topics carry one rear wheel at its dynamic load."""
    run = Run(**VEHICLE).feed(by_receipt(streams()))
    tm = tractor()
    meas = {a[0]: a[2] for a in run.out['measured_net_traction']}
    slips = {a[0]: a[2] for a in run.out['slip']}
    fslips = {a[0]: a[2] for a in run.out['axle_front_slip']}
    assert len(run.out['predicted_drawbar_pull']) == 40
    for i, (t, _rx, p) in enumerate(run.out['predicted_drawbar_pull']):
        r = tm.evaluate_one(slips[t], fslips[t], meas[t])
        assert p == r[0]
        assert run.out['predicted_tractive_efficiency'][i][2] == r[1]
        assert run.out['axle_front_predicted_net_traction'][i][2:] == (r[3], 0.0, r[4])
        assert run.out['axle_rear_predicted_net_traction'][i][2:] == (r[5], 0.0, r[6])
        assert run.out['predicted_net_traction'][i][2] == r[7]        # one rear wheel
        assert run.out['predicted_efficiency'][i][2] == r[8]
        assert r[9] == 0                                      # no iteration: measured pull
        wf = 18e3 - meas[t] * 0.45 / 2.5
        assert r[4] == pytest.approx(wf, abs=1e-9)
    st = {s.name: s for s in run.core.statuses()}['vehicle']
    vals = dict(st.values)
    assert vals['from_measured_pull'] == 40 and vals['fixed_point'] == 0
    assert vals['front_slip'] == 'measured' and float(vals['load_table_error_n']) < 0.5
    assert not run.out['measured_efficiency']        # single-wheel only


def test_predicted_transfer_needs_no_drawbar_force():
    """weight_transfer 'predicted': the fixed point on the predicted pull, published at once
    (no force topic at all), consistent: the loads are static +- P h / L of that P."""
    qs = streams()[:2]                                   # wheel and ground only
    run = Run(**VEHICLE, **{'vehicle.weight_transfer': 'predicted'}).feed(by_receipt(qs))
    tm = tractor()
    assert len(run.out['predicted_drawbar_pull']) == 40
    slips = {a[0]: a[2] for a in run.out['slip']}
    fslips = {a[0]: a[2] for a in run.out['axle_front_slip']}
    for (t, _rx, p), nt_f in zip(run.out['predicted_drawbar_pull'],
                                 run.out['axle_front_predicted_net_traction']):
        r = tm.evaluate_one(slips[t], fslips[t])
        assert p == r[0] and r[9] >= 2
        assert nt_f[4] == pytest.approx(18e3 - p * 0.45 / 2.5, abs=1e-4)
    assert not run.out['measured_net_traction']


def test_no_force_sample_for_a_stamp_falls_back_to_the_fixed_point():
    """With the measured transfer, a stamp without a force sample (force far away) is still
    predicted, by the fixed point, once the force input shows none will come."""
    qs = streams(seconds=2.0)
    qs[2] = [e for e in qs[2] if (e[2] - 100 * S) < 0.5 * S or (e[2] - 100 * S) > 1.5 * S]
    run = Run(**VEHICLE).feed(by_receipt(qs))
    vals = dict({s.name: s for s in run.core.statuses()}['vehicle'].values)
    assert vals['fixed_point'] > 0 and vals['from_measured_pull'] > 0
    assert len(run.out['predicted_drawbar_pull']) == len(run.out['slip']) == 40
    # the force topic delivered first (each ground sample finds the gap settled at once):
    # the same outputs
    late = Run(**VEHICLE).feed(qs[2] + qs[0] + qs[1])
    for k in OUTPUTS:
        assert [(a[0],) + a[2:] for a in late.out[k]] == \
            [(a[0],) + a[2:] for a in run.out[k]], k


def test_a_dead_load_cell_still_gets_predictions():
    """The force topic stops after 1 s: the output sets that wait for it are dropped from the
    wait after the 5 s horizon and predicted then, by the fixed point; every slip stamp gets
    one prediction, except those still inside the horizon at the end."""
    qs = streams(seconds=9.0)
    qs[2] = [e for e in qs[2] if e[2] - 100 * S < 1 * S]
    run = Run(**VEHICLE).feed(by_receipt(qs))
    n_slip, n_pred = len(run.out['slip']), len(run.out['predicted_drawbar_pull'])
    assert n_slip == 180
    assert n_pred + run.core.unpaired['force'] == n_slip
    assert run.core.unpaired['force'] < 110           # ~5 s of 20 Hz still waiting
    vals = dict({s.name: s for s in run.core.statuses()}['vehicle'].values)
    assert vals['fixed_point'] > 40


def test_tractor_outputs_do_not_depend_on_how_the_topics_interleave():
    qs = streams()
    ref = Run(**VEHICLE).feed(by_receipt(qs)).out
    rng = random.Random(5)
    for _ in range(10):
        order = [list(q) for q in qs]
        ev = []
        while order:
            q = rng.choice(order)
            ev.append(q.pop(0))
            if not q:
                order.remove(q)
        got = Run(**VEHICLE).feed(ev).out
        for k in OUTPUTS:
            assert [(a[0],) + a[2:] for a in got[k]] == [(a[0],) + a[2:] for a in ref[k]], k


def test_measured_tractive_efficiency_uses_every_driven_wheel():
    """F v / sum of T omega over the driven axles' joints (both axles: MFWD); the ground
    speed at the wheel's rate, so no interpolation of the (quadratic) power is involved."""
    run = Run(**VEHICLE).feed(by_receipt(streams(ground_hz=50.0)))
    meas = {a[0]: a[2] for a in run.out['measured_net_traction']}
    assert len(run.out['measured_tractive_efficiency']) == 100
    for t, _rx, eta in run.out['measured_tractive_efficiency']:
        ts = (t - 100 * S) / 1e9
        power = sum(a * b for a, b in zip(wheel_speeds(ts), torques(ts)))
        assert eta == pytest.approx(meas[t] * 1.6 / power, rel=1e-12)
    # 2WD: only the rear wheels' power counts
    run = Run(**dict(VEHICLE, **{'axle.front.driven': False})).feed(
        by_receipt(streams(ground_hz=50.0)))
    t, _rx, eta = run.out['measured_tractive_efficiency'][3]
    ts = (t - 100 * S) / 1e9
    power = sum(a * b for a, b in list(zip(wheel_speeds(ts), torques(ts)))[2:])
    assert eta == pytest.approx(meas[t] * 1.6 / power, rel=1e-12)


def test_unmeasured_driven_front_takes_the_lead_rule():
    """Only the rear joints in the message (front joints unset): the front slip published
    and used is 1 - (1 - s_r)/(1 + lead); no measured TE (the front power is unknown)."""
    v = dict(VEHICLE)
    del v['axle.front.joints']
    rear_only = lambda t: wheel_speeds(t)[2:]
    qs = streams(speeds=rear_only, effort=False)
    qs[0] = [(k, cdr.joint_state(int(100 * S + i * S / 50), rear_only(i / 50),
                                 names=JOINTS[2:]), rx) for i, (k, _, rx) in enumerate(qs[0])]
    run = Run(**v).feed(by_receipt(qs))
    for (_t, _, s, vr, _v), (_t2, _, sf, vf, _v2) in zip(run.out['slip'],
                                                         run.out['axle_front_slip']):
        assert sf == pytest.approx(1 - (1 - s) / 1.02, abs=1e-15)
        assert vf == pytest.approx(vr * 1.02, abs=1e-12)
    assert not run.out['measured_tractive_efficiency']
    assert len(run.out['predicted_drawbar_pull']) == 40


def test_configuration_errors():
    v = dict(VEHICLE)
    del v['axle.rear.joints']
    with pytest.raises(ConfigurationError, match='axle.rear.joints'):
        Run(**v)
    with pytest.raises(ConfigurationError, match='wheel_speed_type'):
        Run(**VEHICLE, wheel_speed_type='twist')
    with pytest.raises(ConfigurationError, match='axle.rear.driven'):
        Run(**dict(VEHICLE, **{'axle.rear.driven': False}))


def test_missing_joint_is_a_decode_problem_not_a_crash():
    run = Run(**VEHICLE)
    run.core.wheel(cdr.joint_state(100 * S, [1.0, 1.0], names=('rear_left', 'rear_right')),
                   100 * S)
    st = run.core.input_stats('wheel_speed')
    assert st.decode_errors == 1 and 'front_left' in st.last_problem


def test_live_vehicle_change_rebuilds_the_tractor():
    run = Run(**VEHICLE)
    g0 = run.core.model_generation
    prop = run.core.propose({'axle.front.static_load_kn': 20.0})
    assert prop.model_changed and prop.tractor is not None
    run.core.apply(prop)
    assert run.core.model_generation == g0 + 1
    assert run.core.tractor.vehicle.front.static_load == 20e3
    assert run.core.vehicle_params['axle.front.static_load_kn'] == 20.0
    with pytest.raises(Exception, match='read-only'):
        run.core.propose({'axle.rear.joints': ['a', 'b']})
    with pytest.raises(Exception, match='axle.front.wheels'):
        run.core.propose({'axle.front.wheels': 9})
    # a new rear rolling radius applies to the next slip without a rebuild
    prop = run.core.propose({'axle.rear.rolling_radius_m': 0.8})
    assert not prop.model_changed
    run.core.apply(prop)
    assert run.core.slip_radius_m == 0.8 and run.core.model_generation == g0 + 1
    # the front made undriven live: the measured TE counts the rear wheels' power only,
    # the front axle's prediction is its motion resistance
    run.core.apply(run.core.propose({'axle.front.driven': False}))
    run.feed(by_receipt(streams(ground_hz=50.0)))
    meas = {a[0]: a[2] for a in run.out['measured_net_traction']}
    t, _rx, eta = run.out['measured_tractive_efficiency'][3]
    ts = (t - 100 * S) / 1e9
    power = sum(a * b for a, b in list(zip(wheel_speeds(ts), torques(ts)))[2:])
    assert eta == pytest.approx(meas[t] * 1.6 / power, rel=1e-12)
    assert all(a[2] < 0 for a in run.out['axle_front_predicted_net_traction'])


def test_single_wheel_mode_is_unchanged():
    """vehicle.kind single_wheel (default): no tractor output, no vehicle status, and the
    vehicle parameters (even a tractor's) change nothing."""
    qs = streams()
    ref = Run(wheel_joint='rear_left').feed(by_receipt(qs)).out
    other = Run(wheel_joint='rear_left', **{k: v for k, v in VEHICLE.items()
                                            if k != 'vehicle.kind'}).feed(by_receipt(qs)).out
    for k in OUTPUTS:
        assert other[k] == ref[k], k
        if OUTPUTS[k].tractor_only:
            assert ref[k] == []
    names = [s.name for s in Run().core.statuses()]
    assert 'vehicle' not in names
    assert set(outputs_for(False)) == {k for k, o in OUTPUTS.items() if not o.tractor_only}


def test_the_mfwd_bag_gives_the_slips_its_wheel_speeds_imply():
    """The bundled 4-joint bag through the core (in stamp order): every published rear and
    front slip equals the one computed here from the bag's own wheel speeds (decoded by
    rosbags) and ground speed at that stamp."""
    from tire_traction.bagio import open_bag
    from tire_traction.config import model_parameters_from_file, vehicle_parameters_from_file
    from tire_traction.resources import bag_path, config_path
    bag, cfg = bag_path('mfwd_tractor'), config_path('mfwd_tractor.yaml')
    params = {**model_parameters_from_file(cfg), **vehicle_parameters_from_file(cfg)}
    wheel, ground, ev = {}, {}, []
    with open_bag(bag) as b:
        for m in b.messages(['/wheel_speed', '/ground_speed', '/drawbar_force']):
            k = {'/wheel_speed': 'w', '/ground_speed': 'g', '/drawbar_force': 'f'}[m.topic]
            ev.append((k, bytes(m.data), m.log_time_ns))
            if k == 'w':
                msg = cdr.decode(cdr.JOINT_STATE, bytes(m.data))
                t = msg.header.stamp.sec * S + msg.header.stamp.nanosec
                wheel[t] = dict(zip(msg.name, msg.velocity))
            elif k == 'g':
                msg = cdr.decode(cdr.TWIST_STAMPED, bytes(m.data))
                ground[msg.header.stamp.sec * S + msg.header.stamp.nanosec] = msg.twist.linear.x
    ev = ev[:9000]                                           # ~75 s: the first two passes
    run = Run(**params).feed(ev)
    assert len(run.out['slip']) > 500
    wt = np.array(sorted(wheel))
    checked = 0
    for (t, _, s, _vr, v), (_, _, sf, _vf, _) in zip(run.out['axle_rear_slip'],
                                                    run.out['axle_front_slip']):
        i = np.searchsorted(wt, t)
        ta, tb = wt[i - 1], wt[i]
        lam = (t - ta) / (tb - ta)

        def om(*names, ta=ta, tb=tb, lam=lam):
            a = np.mean([wheel[ta][n] for n in names])
            b = np.mean([wheel[tb][n] for n in names])
            return a + (b - a) * lam
        assert v == ground[t]
        # slip_ratio: within the 1 % skid tolerance a negative slip is 0
        assert s == pytest.approx(max(0.0, 1 - v / (om("rear_left", "rear_right") * RR)),
                                  abs=1e-12)
        assert sf == pytest.approx(1 - v / (om('front_left', 'front_right') * RF), abs=1e-12)
        checked += 1
    assert checked == len(run.out['slip'])
    # the bag was made with lead 0.02: its measured front slip follows the lead rule
    # up to the encoder noise
    d = [sf - (1 - (1 - s) / 1.02) for (_, _, s, *_), (_, _, sf, *_) in
         zip(run.out['axle_rear_slip'], run.out['axle_front_slip'])]
    assert abs(float(np.mean(d))) < 2e-3 and math.isfinite(float(np.std(d)))
