"""The map of the bundled field run is pinned: the content of ``map.geojson`` and
``map.mcap``, the pixels of ``map.png`` (size, mode and every RGBA value, decoded with
Pillow: the file's bytes may differ, e.g. by its zlib level) and what the estimation core
gave the map (``collect_bag``: every estimate's slip, prediction, measured pull and
efficiency, every position, the passes) hash to what the code before the speed-up of issue
23 (main at 5342c3a) computed, so a faster read or render cannot change what the map says
(the PNG's pixels were re-pinned once, when its layout moved to fixed margins).
The bag's absolute path (it appears in the summary) is replaced by ``BAG`` before hashing,
so the digests do not depend on where the tree lives.  Regenerate (only for an intended
change of the map) with ``python test/field/test_map_pinned.py``."""
import hashlib
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / 'bags' / 'field_zones'
PARAMS = ROOT / 'config' / 'field_zones.yaml'

#: computed with the code of main at 5342c3a (before the speed-up), but for the PNG
PINNED = {
    'collect': 'd7a5c057c8ea333d45c95f577887733c187ec2e2e2ca49c2042150ead3d5ae17',
    'geojson': 'aec07eed493af75224d70d7236eb82a47f90af337641020f752e16fcc355b261',
    'mcap': '8a639fab5e18c2b7cc11b8bb95ca2c15208cafcfb19b134b454664c2db72f8c1',
    # the PNG's layout changed on purpose (fixed margins instead of tight_layout, issue 23
    # round 6); its pixels were re-pinned then, from a figure checked by eye
    'png_pixels': '9c97bdadf585c067b4e5d0ab82fbbf0851cdaf1e355b31462bfaeedcf36f37ba',
}


def _h(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


def collect_digest() -> str:
    """The core's outputs as ``collect_bag`` captured them, every float by its repr."""
    from tire_traction.cli.common import load_node_params
    from tire_traction.estimator.offline import collect_bag
    col = collect_bag(str(BAG), load_node_params(PARAMS))
    doc = {name: sorted((int(t), repr(v)) for t, v in getattr(col, name).items())
           for name in ('slip', 'predicted', 'measured', 'efficiency', 'position')}
    seg = col.segmentation
    doc['passes'] = [(p.index, p.skipped, p.trim_start_ns, p.trim_end_ns) for p in seg.passes]
    return _h(json.dumps(doc).encode())


def map_digests(out: Path) -> dict:
    """Run ``tire-traction map`` into ``out``; the digests of its GeoJSON and MCAP."""
    from mcap.reader import make_reader

    from tire_traction.cli import map as map_cli
    assert map_cli.main([str(BAG), '--params', str(PARAMS), '--out', str(out), '--force',
                         '--quiet']) == 0
    bag = str(BAG).encode()
    geo = (out / 'map.geojson').read_bytes().replace(bag, b'BAG')
    parts = []
    with open(out / 'map.mcap', 'rb') as f:
        for schema, channel, msg in make_reader(f).iter_messages(log_time_order=True):
            parts.append(json.dumps([schema.name, schema.encoding, schema.data.decode(),
                                     channel.topic, channel.message_encoding, msg.log_time,
                                     msg.publish_time, msg.sequence,
                                     msg.data.replace(bag, b'BAG').decode()]))
    from PIL import Image
    with Image.open(out / 'map.png') as im:
        png = f'{im.size} {im.mode} {_h(im.tobytes())}'
    return {'geojson': _h(geo), 'mcap': _h('\n'.join(parts).encode()), 'png_pixels': _h(
        png.encode())}


@pytest.fixture(scope='module')
def digests(tmp_path_factory):
    d = map_digests(tmp_path_factory.mktemp('pinned') / 'map')
    d['collect'] = collect_digest()
    return d


@pytest.mark.parametrize('what', sorted(PINNED))
def test_map_content_is_what_the_code_before_the_speed_up_gave(digests, what):
    assert digests[what] == PINNED[what], what


if __name__ == '__main__':   # print the digests of the code as it is now
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        out = map_digests(Path(d) / 'map')
    out['collect'] = collect_digest()
    json.dump(out, sys.stdout, indent=1)
    print()
