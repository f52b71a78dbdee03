"""Issue 12: the bundled run rewritten the ways real recorders write bags (Humble to Kilted,
sqlite3 and MCAP, split, compressed, killed; test/helpers/variants.py, each by an independent
writer) is scored by ``tire-traction replay`` exactly as the source bag -- same points, same
metrics, not truncated, no warning unless the variant names it -- or refused with the
documented message (exit 2).

The slow builders use the short run (the bundled run's first three passes, whose points are
the bundled bag's first three: checked here); the cases of the issue that need the whole run
(one channel per 60 s chunk, 12 split files without metadata.yaml, two sqlite3 recordings
merged) use it.
"""
import contextlib
import io
import json
from typing import NamedTuple, Optional

import pytest

from tire_traction.cli import replay

from helpers import variants as V


class Replayed(NamedTuple):
    rc: int
    doc: Optional[dict]
    err: str


def _replay(path, out, *args) -> Replayed:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = replay.main([str(path), '--json', str(out), '--quiet', *args])
    return Replayed(rc, json.loads(out.read_text()) if rc == 0 else None, err.getvalue())


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """The scores of the sources: the bundled bag, and the short run written by the rosbags
    Writer."""
    d = tmp_path_factory.mktemp('reference')
    full = _replay(V.BUNDLED, d / 'full.json')
    short = _replay(V.write_rosbags(V.short_run(), d / 'short'), d / 'short.json')
    assert full.rc == 0 and short.rc == 0, (full.err, short.err)
    return {'full': full.doc, 'short': short.doc}


def test_the_short_run_is_the_bundled_runs_first_passes(reference):
    assert len(reference['full']['points']) == 9
    assert reference['short']['points'] == reference['full']['points'][:3]
    assert not reference['full']['warnings'] and not reference['short']['warnings']


@pytest.mark.parametrize('name', list(V.VARIANTS))
def test_variant_scores_as_the_source(name, tmp_path, reference):
    v = V.VARIANTS[name]
    path = v.build(V.source(v), tmp_path / name)
    r = _replay(path, tmp_path / 'out.json', *v.args)
    if v.refusal is not None:
        assert r.rc == 2, r.err
        assert v.refusal in r.err.splitlines()[-1], r.err
        return
    assert r.rc == 0, r.err
    ref = reference[v.run]
    assert r.doc['points'] == ref['points']
    assert r.doc['metrics'] == ref['metrics']
    assert r.doc['bag']['truncated'] is False
    warnings = r.doc['warnings']
    if v.warns:
        for w in v.warns:
            assert any(w in x for x in warnings), (w, warnings)
    else:
        assert warnings == []


def test_refusals_say_why_and_what_to_do(tmp_path):
    joints = V.VARIANTS['four_joints_refused']
    r = _replay(joints.build(V.source(joints), tmp_path / 'j'), tmp_path / 'j.json')
    err = r.err.splitlines()[-1]
    assert r.rc == 2 and all(j in err for j in V.FOUR) and '--joint' in err
    lz4 = V.VARIANTS['compression_lz4_refused']
    r = _replay(lz4.build(V.source(lz4), tmp_path / 'z'), tmp_path / 'z.json')
    err = r.err.splitlines()[-1]
    assert r.rc == 2 and 'MESSAGE' in err and 'zstd only' in err and str(tmp_path / 'z') in err
