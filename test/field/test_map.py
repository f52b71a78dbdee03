"""``tire-traction map`` and the library API (tire_traction.field) on the bundled synthetic
field run (bags/field_zones: two soil zones, GNSS position and velocity, strips both ways)
and on runs written with the rosbags Writer.  Checked against what is known independently:
the zones' true cohesion (the synthesiser's truth), cell sizes on the ellipsoid by its radii
of curvature (not pyproj), the files read back with the json, jsonschema and mcap libraries."""
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from helpers.gnss_run import write_gnss_run
from tire_traction.cli import map as map_cli
from tire_traction.cli.common import load_node_params
from tire_traction.errors import FieldError, TireTractionError
from tire_traction.field import build_field_map, has_position
from tire_traction.synth import field as synth

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / 'bags' / 'field_zones'
PARAMS = ROOT / 'config' / 'field_zones.yaml'
C = 'soil.cohesion_kpa'


@pytest.fixture(scope='module')
def fmap():
    return build_field_map([BAG], load_node_params(PARAMS))


def _distance(a, b):
    """[m] between two near points on the WGS84 ellipsoid: the local radii of curvature
    (meridian M, prime vertical N) at their mean latitude -- no projection library."""
    A, E2 = 6_378_137.0, 6.69437999014e-3
    (lo1, la1), (lo2, la2) = (np.radians(a), np.radians(b))
    phi = (la1 + la2) / 2
    w = 1 - E2 * math.sin(phi) ** 2
    m, n = A * (1 - E2) / w ** 1.5, A / math.sqrt(w)
    return math.hypot(m * (la2 - la1), n * math.cos(phi) * (lo2 - lo1))


def test_the_zones_are_recovered(fmap):
    """Every determined cell's 95 % interval holds its zone's true cohesion (12 kPa west,
    40 kPa east of the boundary; K held at its configured = true 0.05 m); the cells with
    one crossing (the last strip's row) say why they are undetermined."""
    assert len(fmap.cells) == 18
    det = [c for c in fmap.cells if c.determined]
    assert len(det) == 12
    for c in det:
        truth = synth.zone_truth(c.easting_m + c.cell_m / 2)[C]
        lo, hi = c.soil[C].ci95
        assert lo <= truth <= hi, (c.column, c.row, c.soil[C], truth)
        assert c.crossings == 3 and c.soil[C].determined
    for c in fmap.cells:
        if not c.determined:
            assert c.crossings == 1 and 'at least 2' in c.reason
            assert c.soil[C].value == 25.0 and math.isnan(c.soil[C].ci95[0])
    # loose soil: the configured (c = 25 kPa) model over-predicts, firm: under-predicts
    for c in fmap.cells:
        west = c.easting_m + c.cell_m / 2 < synth.FIELD_E0 + synth.ZONE_BOUNDARY_M
        assert (c.residual_n < -500) if west else (c.residual_n > 500)
        assert c.residual_n == pytest.approx(c.measured_net_traction_n
                                             - c.predicted_net_traction_n)
        assert 0.5 < c.tractive_efficiency < 0.8


def test_turns_are_not_mapped(fmap):
    """The headland turns (half circles beyond both ends of the strips, plough lifted)
    have positions but no pull: no cell lies outside the strips' span, and only the
    estimates inside passes are mapped."""
    e0 = synth.FIELD_E0
    for c in fmap.cells:
        assert e0 <= c.easting_m and c.easting_m + c.cell_m <= e0 + synth.STRIP_LENGTH_M
    b = fmap.bags[0]
    assert b.passes == synth.STRIPS and b.mapped == sum(c.samples for c in fmap.cells)
    assert b.mapped < 0.8 * b.positioned        # the turns and the trimmed ends are out
    assert b.no_fix == 30 and b.fixes > 6000


def test_geojson_is_rfc7946_with_square_metric_cells(fmap):
    from jsonschema import Draft202012Validator
    doc = json.loads(json.dumps(fmap.geojson(), allow_nan=False))
    schema = json.loads((ROOT / 'tire_traction/schemas/map.schema.json').read_text())
    Draft202012Validator.check_schema(schema)
    assert not list(Draft202012Validator(schema).iter_errors(doc))
    assert doc['type'] == 'FeatureCollection' and isinstance(doc['schema_version'], int)
    for f in doc['features']:
        ring = f['geometry']['coordinates'][0]
        assert ring[0] == ring[-1] and len(ring) == 5
        lon, lat = np.array(ring).T
        assert np.all((11 < lon) & (lon < 12)) and np.all((47 < lat) & (lat < 49))  # lon first
        area2 = float(np.sum(lon[:-1] * lat[1:] - lon[1:] * lat[:-1]))
        assert area2 > 0                                       # counter-clockwise
        sides = [_distance(ring[i], ring[i + 1]) for i in range(4)]
        assert sides == pytest.approx([25.0] * 4, rel=3e-4)    # UTM scale 0.99997 here
        assert f['properties']['soil'][C]['determined'] in (True, False)


def test_map_mcap_reads_back_as_foxglove_geojson(fmap, tmp_path):
    from mcap.reader import make_reader
    paths = fmap.write(tmp_path / 'm')
    assert [Path(p).name for p in paths] == ['map.geojson', 'map.png', 'map.mcap']
    geo = json.loads((tmp_path / 'm' / 'map.geojson').read_text())
    seen = {}
    with open(tmp_path / 'm' / 'map.mcap', 'rb') as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema.name == 'foxglove.GeoJSON' and schema.encoding == 'jsonschema'
            assert json.loads(schema.data)['properties']['geojson']['type'] == 'string'
            assert channel.message_encoding == 'json'
            body = json.loads(json.loads(message.data)['geojson'])
            assert body['type'] == 'FeatureCollection'
            seen[channel.topic] = body
    assert set(seen) == {'/field_map', '/field_track'}
    assert [f['properties'] for f in seen['/field_map']['features']] == \
        [f['properties'] for f in geo['features']]
    assert {f['geometry']['type'] for f in seen['/field_track']['features']} == {'LineString'}
    png = (tmp_path / 'm' / 'map.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n' and len(png) > 20_000


def _split(src, dst_a, dst_b, cut_ns):
    """Split a rosbag2 at a stamp into two bags with the rosbags Reader and Writer."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(src) as r, Writer(dst_a, version=9, storage_plugin=StoragePlugin.MCAP) as a, \
            Writer(dst_b, version=9, storage_plugin=StoragePlugin.MCAP) as b:
        ca = {c.id: a.add_connection(c.topic, c.msgtype, typestore=store) for c in r.connections}
        cb = {c.id: b.add_connection(c.topic, c.msgtype, typestore=store) for c in r.connections}
        for conn, t, data in r.messages():
            (a if t < cut_ns else b).write((ca if t < cut_ns else cb)[conn.id], t, data)


def test_one_bag_maps_as_the_same_bag_split_in_two_files(fmap, tmp_path):
    run_turn = [p for p in synth.build_run()['phases'] if p['kind'] == 'turn'][2]
    cut = synth.START_NS + int((run_turn['t0'] + 6.0) * 1e9)
    _split(BAG, tmp_path / 'a', tmp_path / 'b', cut)
    two = build_field_map([tmp_path / 'a', tmp_path / 'b'], load_node_params(PARAMS))
    assert [b.passes for b in two.bags] == [3, 4]
    assert two.geojson()['features'] == fmap.geojson()['features']


def test_has_position_and_the_error_without_it(tmp_path):
    p = load_node_params(PARAMS)
    assert has_position(BAG, p)
    plow = ROOT / 'bags' / 'plowing_u650'
    assert not has_position(plow, p)
    with pytest.raises(FieldError) as e:
        build_field_map([BAG, plow], p)
    assert isinstance(e.value, TireTractionError)
    msg = str(e.value)
    assert 'plowing_u650' in msg and '/fix' in msg and '/drawbar_force' in msg \
        and '/wheel_speed (sensor_msgs/msg/JointState)' in msg


def _gnss_params(tmp_path):
    p = tmp_path / 'p.yaml'
    p.write_text('/**:\n  ros__parameters:\n    ground_speed_topic: /fix_velocity\n'
                 '    position_topic: /fix\n    wheel_joint: wheel\n')
    return str(p)


def test_cli_errors_exit_2_and_destroy_nothing(tmp_path, capsys):
    params = _gnss_params(tmp_path)
    # no position topic: the bag's topics are named
    assert map_cli.main([str(ROOT / 'bags' / 'plowing_u650'), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert 'no position topic /fix' in err
    assert '/ground_speed (geometry_msgs/msg/TwistStamped)' in err
    assert not (tmp_path / 'o').exists()
    # a position that never has a fix
    bag, fixes = write_gnss_run(tmp_path / 'nofix', seconds=30, no_fix=range(300))
    assert map_cli.main([str(bag), '--params', params, '--out', str(tmp_path / 'o')]) == 2
    assert 'never has a fix' in capsys.readouterr().err
    # an existing output without --force: refused, untouched
    out = tmp_path / 'o2'
    out.mkdir()
    (out / 'map.png').write_text('keep')
    bag, _ = write_gnss_run(tmp_path / 'one', seconds=40)
    assert map_cli.main([str(bag), '--params', params, '--out', str(out)]) == 2
    assert 'exist' in capsys.readouterr().err and (out / 'map.png').read_text() == 'keep'
    # every cell undetermined (one straight pass: one crossing per cell): exit 0, said so
    assert map_cli.main([str(bag), '--params', params, '--out', str(out), '--force']) == 0
    cap = capsys.readouterr()
    assert 'every one of the' in cap.err and 'undetermined' in cap.err
    geo = json.loads((out / 'map.geojson').read_text())
    assert geo['features'] and not any(f['properties']['determined'] for f in geo['features'])
    # a bad cell size and an unknown map parameter
    assert map_cli.main([str(bag), '--params', params, '--out', str(out), '--force',
                         '--cell-m', '0']) == 2
    assert '--cell-m' in capsys.readouterr().err
    bad = tmp_path / 'bad.yaml'
    bad.write_text(Path(params).read_text() + '    map.parameters: [soil.nope]\n')
    assert map_cli.main([str(bag), '--params', str(bad), '--out', str(out), '--force']) == 2
    assert 'map.parameters' in capsys.readouterr().err


def test_flags_override_the_params_file_topics(tmp_path, capsys):
    bag, _ = write_gnss_run(tmp_path / 'run', seconds=40)
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters:\n    ground_speed_topic: /nope\n'
                      '    position_topic: /nope2\n    wheel_joint: wheel\n')
    assert map_cli.main([str(bag), '--params', str(params), '--out', str(tmp_path / 'o'),
                         '--ground-speed-topic', '/fix_velocity', '--position-topic', '/fix',
                         '--quiet']) == 0
    shutil.rmtree(tmp_path / 'o')
