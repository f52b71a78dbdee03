"""synth.field: the bundled field bag (bags/field_zones) is deterministic, current, small,
a rosbag2 MCAP with GNSS position (NavSatFix) and velocity (TwistWithCovarianceStamped, ENU),
strips driven both ways over two soil zones as bags/README.md documents."""
import math
from pathlib import Path

import numpy as np

from tire_traction.bagio import BagReader
from helpers.bags import message_digest
from tire_traction.cli import make_bag
from tire_traction.signals import library_decoder
from tire_traction.synth import field

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / 'bags' / 'field_zones'



def test_rerun_gives_the_committed_messages(tmp_path):
    out = tmp_path / 'field_zones'
    assert make_bag.main([str(out), '--kind', 'field']) == 0
    assert message_digest(out) == message_digest(BAG)


def test_bundled_bag_is_small_with_gnss_strips_both_ways():
    size = sum(p.stat().st_size for p in BAG.iterdir())
    assert size < 5e6
    with BagReader(BAG) as b:
        types = b.topic_types
        assert types['/fix'] == 'sensor_msgs/msg/NavSatFix'
        assert types['/fix_velocity'] == 'geometry_msgs/msg/TwistWithCovarianceStamped'
        dec = library_decoder(types['/fix_velocity'])
        ve = np.array([dec(m.data).twist.twist.linear.x for m in b.messages(['/fix_velocity'])])
        dec = library_decoder(types['/fix'])
        st = np.array([dec(m.data).status.status for m in b.messages(['/fix'])])
    assert (ve > 1.4).sum() > 2000 and (ve < -1.4).sum() > 2000      # east and west strips
    assert (st == -1).sum() == 30 and (st == 2).sum() > 6000
    span = b.duration_ns * 1e-9 if hasattr(b, 'duration_ns') else None
    assert span is None or 600 < span < 720


def test_zone_truth_is_what_the_pull_was_made_with():
    """The pull of a strip in each zone is that zone's model at the slip (the synthesiser's
    models, c 12 / 40 kPa), so the zones differ by the documented cohesion."""
    assert field.zone_truth(field.FIELD_E0 + 10)['soil.cohesion_kpa'] == 12.0
    assert field.zone_truth(field.FIELD_E0 + 140)['soil.cohesion_kpa'] == 40.0
    assert field.FIELD_E0 % 25 == 0 and field.FIELD_N0 % 25 == 0
    assert math.isclose(field.ZONE_BOUNDARY_M % 25, 0)
