"""synth.mfwd: the bundled MFWD bag is deterministic, current, small, labelled synthetic, a
well-formed rosbag2 MCAP with four wheel joints and torques, made from its documented
parameter set (config/mfwd_tractor.yaml)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from helpers import cdr
from helpers.bags import message_digest
from tire_traction.cli import make_bag
from tire_traction.synth import mfwd

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / 'bags' / 'mfwd_tractor'



def test_rerun_gives_the_committed_messages(tmp_path):
    out = tmp_path / 'mfwd_tractor'
    assert make_bag.main([str(out), '--kind', 'mfwd']) == 0
    assert message_digest(out) == message_digest(BAG)
    assert make_bag.main([str(out), '--kind', 'mfwd']) == 2          # exists
    assert make_bag.main([str(out), '--kind', 'mfwd', '--rate', '60', '--force']) == 2


def test_bundled_bag_is_small_rosbag2_mcap_with_four_joints():
    meta = yaml.safe_load((BAG / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and meta['version'] == 9
    types = {t['topic_metadata']['name']: t['topic_metadata']['type']
             for t in meta['topics_with_message_count']}
    assert types == {'/wheel_speed': 'sensor_msgs/msg/JointState',
                     '/ground_speed': 'geometry_msgs/msg/TwistStamped',
                     '/drawbar_force': 'geometry_msgs/msg/WrenchStamped'}
    assert sum(p.stat().st_size for p in BAG.iterdir()) < 5_000_000
    from tire_traction.bagio import open_bag
    with open_bag(BAG) as b:
        m = next(iter(b.messages(['/wheel_speed'])))
    js = cdr.decode(cdr.JOINT_STATE, bytes(m.data))
    assert list(js.name) == ['front_left', 'front_right', 'rear_left', 'rear_right']
    assert len(js.velocity) == len(js.effort) == len(js.position) == 4
    readme = (REPO / 'bags' / 'README.md').read_text()
    sec = readme[readme.index('## `mfwd_tractor/`'):]
    assert 'SYNTHETIC' in sec.split('\n', 2)[0] + sec[:600]


def test_the_run_follows_its_documented_tractor():
    """The synthesised signals are the documented tractor's: the front wheels' speeds follow
    the lead from the rear ones, the force in the steady part of each pass is the predicted
    pull at that slip (within its noise), the torques are GT r."""
    run = mfwd.build_run()
    tm = mfwd.true_tractor()
    v = tm.vehicle
    vel = run['wheel']['value']
    wr = vel[:, 2:].mean(axis=1)
    wf = vel[:, :2].mean(axis=1)
    moving = wr > 0.5
    ratio = (wf[moving] * v.front.rolling_radius) / (wr[moving] * v.rear.rolling_radius)
    assert np.median(ratio) == pytest.approx(1.02, abs=5e-4)          # the lead
    t_f = (run['force']['t'] - run['force']['t'][0]) / 1e9
    t_w = (run['wheel']['t'] - run['wheel']['t'][0]) / 1e9
    s_r = run['wheel']['rear_slip']
    for ph in run['phases']:
        if ph['kind'] != 'pass':
            continue
        m = (t_f > ph['t0'] + 8) & (t_f < ph['t1'] - 5)
        mw = (t_w > ph['t0'] + 8) & (t_w < ph['t1'] - 5)
        pulls = [tm.evaluate_one(x)[0] for x in s_r[mw]]
        # draft noise 4 % (AR(1), 0.6 s) over ~15 s: ~1 % on the mean
        assert run['force']['value'][m].mean() == pytest.approx(np.mean(pulls), rel=0.03)
        assert np.mean(s_r[mw]) == pytest.approx(ph['slip'], abs=0.01)
    i = np.flatnonzero(moving)[5000]
    st = tm.solve(s_r[i])
    np.testing.assert_allclose(run['wheel']['effort'][i, 2:] / (st.rear.gross_traction / 2
                                                               * v.rear.rolling_radius),
                               1.0, atol=0.05)
    assert run['wheel']['effort'].min() > 0


def test_config_file_is_the_documented_parameter_set():
    from tire_traction.config import (model_parameters_from_file, validate_vehicle,
                                      vehicle_parameters_from_file)
    cfg = REPO / 'config' / 'mfwd_tractor.yaml'
    mp = model_parameters_from_file(cfg)
    assert {k: mp[k] for k in mfwd.TRUE_MODEL_PARAMETERS} == mfwd.TRUE_MODEL_PARAMETERS
    assert validate_vehicle(vehicle_parameters_from_file(cfg)) == \
        validate_vehicle(mfwd.TRUE_VEHICLE_PARAMETERS)
    readme = (REPO / 'bags' / 'README.md').read_text()
    for k, val in mfwd.TRUE_VEHICLE_PARAMETERS.items():
        if not isinstance(val, list):
            assert f'`{k}`' in readme, k
