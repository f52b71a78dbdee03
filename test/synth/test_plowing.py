"""synth: the bundled bag is deterministic, current, and a well-formed rosbag2 MCAP."""
from pathlib import Path

import yaml

from helpers.bags import message_digest
from tire_traction.cli import make_bag
from tire_traction.synth import plowing as synth

BAG = Path(__file__).resolve().parents[2] / 'bags' / 'plowing_u650'



def test_rerun_gives_same_messages(tmp_path):
    out = tmp_path / 'plowing_u650'
    assert make_bag.main([str(out)]) == 0
    assert message_digest(out) == message_digest(BAG)
    assert make_bag.main([str(out)]) == 2            # exists: refused without --force
    assert make_bag.main([str(out), '--force']) == 0


def test_bundled_bag_is_rosbag2_mcap():
    meta = yaml.safe_load((BAG / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and meta['version'] == 9
    assert meta['relative_file_paths'] == ['plowing_u650.mcap']
    types = {t['topic_metadata']['name']: t['topic_metadata']['type']
             for t in meta['topics_with_message_count']}
    assert types == {'/wheel_speed': 'sensor_msgs/msg/JointState',
                     '/ground_speed': 'geometry_msgs/msg/TwistStamped',
                     '/drawbar_force': 'geometry_msgs/msg/WrenchStamped'}
    for t in meta['topics_with_message_count']:
        assert t['topic_metadata']['serialization_format'] == 'cdr'
        assert t['topic_metadata']['offered_qos_profiles']
    size = sum(p.stat().st_size for p in BAG.iterdir())
    assert size < 5_000_000
    from mcap.reader import make_reader
    with open(BAG / 'plowing_u650.mcap', 'rb') as fh:
        r = make_reader(fh)
        assert r.get_header().profile == 'ros2'
        s = r.get_summary()
        assert {sc.encoding for sc in s.schemas.values()} == {'ros2msg'}
        assert {ch.message_encoding for ch in s.channels.values()} == {'cdr'}
        assert s.statistics.message_count == meta['message_count']
    # decodable by mcap_ros2 from the embedded schemas (what ros2 bag play relies on)
    from mcap_ros2.decoder import DecoderFactory
    with open(BAG / 'plowing_u650.mcap', 'rb') as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        seen = {}
        for _schema, channel, _msg, dec in r.iter_decoded_messages(log_time_order=False):
            seen.setdefault(channel.topic, dec)
            if len(seen) == 3:
                break
    assert seen['/wheel_speed'].name == [synth.JOINT_NAME]
    assert len(seen['/wheel_speed'].effort) == 0            # no torque: none published
    assert 1.0 <= seen['/ground_speed'].twist.linear.x <= 2.0
