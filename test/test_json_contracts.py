"""The JSON documents the commands write keep their contract (docs/json.md).

Each command runs once on copies of the bundled bags (relative paths, from a temporary
working directory: the documents hold no machine-specific path); its real output is
validated against its schema with ``jsonschema.Draft202012Validator``.  A key added to any
object of an output without its schema knowing fails (every object is closed); the schemas
themselves are strict (closed objects, required keys, a description on every property); the
JSON examples in the docs are the code's output (``python test/test_json_contracts.py``
regenerates docs/json.md's), and no doc shows a hand-written JSON example.  Values are
checked against what another path computes: the bag's own metadata and the rosbags
reader for ``estimate``, the replay's points and metrics for ``calibrate``.
"""
import contextlib
import copy
import json
import math
import os
import re
import shutil
import sys
from pathlib import Path

import pytest

jsonschema = pytest.importorskip('jsonschema')
#: one worker runs the module (make test: --dist loadgroup), so the commands run once
pytestmark = pytest.mark.xdist_group('json_contracts')

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tire_traction import schemas  # noqa: E402

DOC = REPO / 'docs' / 'json.md'
IDENTIFY = '/**:\n  ros__parameters:\n    identify:\n      enabled: true\n'

#: document -> the command lines run (relative to the working directory of ``_run_all``);
#: the first one of each is the example in docs/json.md
RUNS = {
    'model': [['model', '--json', 'model.json', '--quiet'],
              ['model', '--models', 'constant,elliptic,brixius,wismer_luth', '--slip-step',
               '0.1', '--json', 'model_all.json', '--quiet'],
              ['model', '--params', 'config/mfwd_tractor.yaml', '--slip-step', '0.1',
               '--json', 'model_tractor.json', '--quiet']],
    'replay': [['replay', 'bags/plowing_u650', '--json', 'replay.json', '--quiet'],
               ['replay', 'bags/mfwd_tractor', '--params', 'config/mfwd_tractor.yaml',
                '--models', 'all', '--json', 'replay_tractor.json', '--quiet']],
    'calibrate': [['calibrate', 'bags/plowing_u650', '--json', 'calibrate.json'],
                  ['calibrate', 'bags/mfwd_tractor', '--params', 'config/mfwd_tractor.yaml',
                   '--no-cv', '--json', 'calibrate_tractor.json']],
    'calibrate_online': [['calibrate', 'bags/plowing_u650', '--online', '--json',
                          'calibrate_online.json']],
    'estimate': [['estimate', 'bags/plowing_u650', '--params', 'identify.yaml', '--out',
                  'plowing_u650_estimate', '--json', 'estimate.json', '--quiet'],
                 ['estimate', 'bags/mfwd_tractor', '--params', 'config/mfwd_tractor.yaml',
                  '--out', 'mfwd_estimate', '--json', 'estimate_tractor.json', '--quiet'],
                 ['estimate', 'bags/field_zones', '--params', 'config/field_zones.yaml',
                  '--out', 'field_estimate', '--json', 'estimate_field.json', '--quiet']],
}


#: documents checked like those of RUNS (schema, closed everywhere) but shown in their own
#: page (docs/field.md): document -> (command line, the file it writes)
OTHER_RUNS = {
    'map': (['map', 'bags/field_zones', '--params', 'config/field_zones.yaml', '--out',
             'field_map'], 'field_map/map.geojson'),
}


@contextlib.contextmanager
def _cwd(path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def _run_all(work):
    """Run every command of RUNS in ``work`` (bags and config copied there first); return
    {output file name: (document name, parsed JSON)}."""
    from tire_traction.cli.main import main
    for d in ('bags/plowing_u650', 'bags/mfwd_tractor', 'bags/field_zones', 'config'):
        shutil.copytree(REPO / d, work / d)
    (work / 'identify.yaml').write_text(IDENTIFY)
    out = {}
    with _cwd(work), contextlib.redirect_stdout(open(os.devnull, 'w')):
        for name, runs in RUNS.items():
            for argv in runs:
                assert main(argv) == 0, argv
                target = argv[argv.index('--json') + 1]
                out[target] = (name, json.loads(Path(target).read_text()))
    return out


def _run_others(work):
    """Run OTHER_RUNS in ``work`` (after :func:`_run_all`); {file: (document, JSON)}."""
    from tire_traction.cli.main import main
    out = {}
    with _cwd(work), contextlib.redirect_stdout(open(os.devnull, 'w')):
        for name, (argv, target) in OTHER_RUNS.items():
            assert main(argv) == 0, argv
            out[target] = (name, json.loads(Path(target).read_text()))
    return out


@pytest.fixture(scope='module')
def work(tmp_path_factory):
    return tmp_path_factory.mktemp('json_contracts')


@pytest.fixture(scope='module')
def outputs(work):
    return _run_all(work)


@pytest.fixture(scope='module')
def all_outputs(work, outputs):
    """RUNS' outputs and OTHER_RUNS' (the commands of the other documents)."""
    return {**outputs, **_run_others(work)}


# ------------------------------------------------------------------------ the schemas
def test_every_schema_is_draft_2020_12_and_strict():
    assert set(schemas.names()) >= set(RUNS)
    for name in schemas.names():
        s = schemas.load(name)
        assert s['$schema'] == 'https://json-schema.org/draft/2020-12/schema', name
        jsonschema.Draft202012Validator.check_schema(s)
        v = s['properties']['schema_version']
        assert isinstance(v['const'], int) and v['type'] == 'integer', name
        assert 'schema_version' in s['required'], name
        assert schemas.version(name) == v['const']
        for where, node in _schema_nodes(s):
            if node.get('type') == 'object' or 'properties' in node:
                assert 'additionalProperties' in node, f'{name}: {where} is open'
                assert node['additionalProperties'] is not True, f'{name}: {where} is open'
            if 'properties' in node and node.get('additionalProperties') is False:
                missing = set(node.get('required', ())) - set(node['properties'])
                assert not missing, f'{name}: {where} requires unknown {missing}'
            for key, prop in node.get('properties', {}).items():
                assert prop.get('description'), f'{name}: {where}/{key} has no description'


def _schema_nodes(node, where='#'):
    if isinstance(node, dict):
        yield where, node
        for k, v in node.items():
            yield from _schema_nodes(v, f'{where}/{k}')
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _schema_nodes(v, f'{where}/{i}')


def test_every_ref_resolves_among_the_bundled_schemas():
    """A ``$ref`` (``season`` embeds ``replay.schema.json#/properties/metrics``, ...) points
    at a part of a bundled schema that exists: renaming a key there cannot leave it
    dangling."""
    from referencing import Registry, Resource
    bundled = [schemas.load(n) for n in schemas.names()]
    registry = Registry().with_resources((s['$id'], Resource.from_contents(s))
                                         for s in bundled)
    refs = 0
    for s in bundled:
        resolver = registry.resolver(base_uri=s['$id'])
        for where, node in _schema_nodes(s):
            if isinstance(node.get('$ref'), str):
                target = resolver.lookup(node['$ref']).contents
                assert isinstance(target, dict) and target, f"{s['$id']} {where}"
                refs += 1
    assert refs >= 5


def test_schemas_ship_with_the_package_and_unknown_names_are_refused():
    files = sorted(p.name for p in (REPO / 'tire_traction' / 'schemas').glob('*.schema.json'))
    assert [f'{n}.schema.json' for n in schemas.names()] == files
    with pytest.raises(schemas.SchemaError, match="no schema 'nope'"):
        schemas.load('nope')
    setup = (REPO / 'setup.py').read_text()
    assert "'*.schema.json'" in setup and 'package_data' in setup


def test_validate_names_the_place_and_the_fault():
    doc = {'schema_version': schemas.version('estimate')}
    missing = len(schemas.load('estimate')['required']) - 1
    with pytest.raises(schemas.SchemaError, match=r"estimate document: \(top level\): "
                                                  r"'bag' is a required property "
                                                  rf"\(and {missing - 1} more\)"):
        schemas.validate(doc, 'estimate')
    assert len(schemas.errors(doc, 'estimate')) == missing == 10    # one per missing key
    doc = {'schema_version': 'one'}
    assert any(e.startswith('schema_version: ') for e in schemas.errors(doc, 'estimate'))


# ------------------------------------------------------------------------ real outputs
def test_every_output_matches_its_schema(all_outputs):
    assert {name for name, _ in all_outputs.values()} == set(RUNS) | set(OTHER_RUNS)
    for target, (name, doc) in all_outputs.items():
        assert doc['schema_version'] == schemas.version(name), target
        if name in RUNS:                 # json_document's; GeoJSON keeps its `type` first
            assert list(doc)[0] == 'schema_version', target
        assert schemas.errors(doc, name) == [], target
        _no_nan(doc, target)


def _no_nan(x, where):
    if isinstance(x, float):
        assert math.isfinite(x), where
    elif isinstance(x, dict):
        for k, v in x.items():
            _no_nan(v, f'{where}/{k}')
    elif isinstance(x, list):
        for i, v in enumerate(x):
            _no_nan(v, f'{where}/{i}')


def _objects(x, path=()):
    if isinstance(x, dict):
        yield path, x
        for k, v in x.items():
            yield from _objects(v, path + (k,))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _objects(v, path + (i,))


def test_a_key_the_schema_does_not_know_fails_anywhere(all_outputs):
    """Every object of every real output, the top level included, refuses a new key: an
    output that grows a key without its schema (and docs/json.md) fails here."""
    checked = 0
    for target, (name, doc) in all_outputs.items():
        doc = copy.deepcopy(doc)
        for path, obj in list(_objects(doc)):
            obj['__unexpected__'] = {'__unexpected__': True}
            try:
                assert schemas.errors(doc, name), f'{target}: {"/".join(map(str, path))} ' \
                                                  f'accepts a key its schema does not know'
            finally:
                del obj['__unexpected__']
            checked += 1
    assert checked > 300


def test_a_renamed_or_missing_key_fails(outputs):
    """The old unversioned keys are refused: ``mad`` for ``mad_n``, ``unit`` beside the
    metrics, ``pass_number`` for ``pass``; a missing ``schema_version`` too."""
    doc = copy.deepcopy(outputs['replay.json'][1])
    m = doc['metrics']['elliptic']
    for old, new in (('mad', 'mad_n'), ('rmsd', 'rmsd_n')):
        m[old] = m.pop(new)
        assert schemas.errors(doc, 'replay'), old
        m[new] = m.pop(old)
    m['unit'] = 'N'
    assert schemas.errors(doc, 'replay')
    del m['unit']
    p = doc['points'][0]
    p['pass_number'] = p.pop('pass')
    assert schemas.errors(doc, 'replay')
    p['pass'] = p.pop('pass_number')
    v = doc.pop('schema_version')
    assert schemas.errors(doc, 'replay')
    doc['schema_version'] = v + 1
    assert schemas.errors(doc, 'replay')
    doc['schema_version'] = v
    assert schemas.errors(doc, 'replay') == []


def test_new_json_options_refuse_an_existing_file_and_a_clash(tmp_path, capsys):
    """``estimate --json`` and ``calibrate --json`` (new in version 1) refuse an existing
    file without --force and an output that is another output of the call, before any
    work: exit 2, one line naming the option, nothing written."""
    from tire_traction.cli.main import main
    old = tmp_path / 'old.json'
    old.write_text('{"kept": true}')
    bag = str(REPO / 'bags' / 'plowing_u650')
    out = tmp_path / 'log'
    assert main(['estimate', bag, '--out', str(out), '--json', str(old)]) == 2
    assert '--json' in capsys.readouterr().err and not out.exists()
    assert main(['estimate', bag, '--out', str(out), '--json', str(out), '--force']) == 2
    assert 'different' in capsys.readouterr().err and not out.exists()
    assert main(['calibrate', bag, '--json', str(old)]) == 2
    assert '--json' in capsys.readouterr().err
    assert main(['calibrate', bag, '--json', str(old), '--out', str(old), '--force']) == 2
    assert 'different files' in capsys.readouterr().err
    assert old.read_text() == '{"kept": true}'


# ------------------------------------------------------------------------ their values
def test_replay_points_and_metrics_by_hand(outputs):
    """The replay's metrics recomputed from its own points with numpy (MAD, RMSD [N])."""
    import numpy as np
    _, doc = outputs['replay.json']
    d = np.array([p['measured_net_traction_n'] for p in doc['points']])
    for kind, m in doc['metrics'].items():
        pred = np.array([p['predicted_net_traction_n'][kind] for p in doc['points']])
        assert m['mad_n'] == pytest.approx(np.mean(np.abs(pred - d)), rel=1e-12)
        assert m['rmsd_n'] == pytest.approx(np.sqrt(np.mean((pred - d) ** 2)), rel=1e-12)
        assert m['points'] == len(d) == 9
    assert [p['pass'] for p in doc['points']] == [p['pass'] for p in doc['passes']
                                                 if not p['skipped']]
    _, tr = outputs['replay_tractor.json']
    e = tr['efficiency']
    meas = np.array([p['measured_efficiency'] for p in e['points']])
    for kind, m in e['metrics'].items():
        pred = np.array([p['predicted_efficiency'][kind] for p in e['points']])
        assert m['mad'] == pytest.approx(np.mean(np.abs(pred - meas)), rel=1e-12)


def test_calibrate_points_and_starting_fit_equal_the_replay(outputs):
    """calibrate reads and scores the run through its own path (read_points, its metrics):
    its points equal the replay's, and its fit at the starting values equals the replay's
    metrics of the same model at the same parameters."""
    _, rep = outputs['replay.json']
    _, cal = outputs['calibrate.json']
    assert cal['model'] == 'elliptic' and cal['level'] == 'single_wheel'
    for a, b in zip(cal['points'], rep['points'], strict=True):
        assert a['pass'] == b['pass']
        for k in ('slip', 'measured_net_traction_n', 'standard_error_n', 'n'):
            assert a[k] == b[k], k
        assert a['predicted_before_n'] == pytest.approx(
            b['predicted_net_traction_n']['elliptic'], rel=1e-12)
    before, ref = cal['goodness_of_fit']['before'], rep['metrics']['elliptic']
    for k in before:
        assert before[k] == pytest.approx(ref[k], rel=1e-12), k
    fitted = cal['goodness_of_fit']['fitted']
    assert fitted['rmssd'] <= before['rmssd']
    for n, p in cal['parameters'].items():
        lo, hi = p['ci95']
        assert lo < p['value'] < hi and p['bounds'][0] <= p['value'] <= p['bounds'][1], n
        assert hi - p['value'] == pytest.approx(cal['t_quantile'] * p['stderr'], rel=1e-9)
    _, tr = outputs['calibrate_tractor.json']
    assert tr['level'] == 'tractor' and tr['goodness_of_fit']['leave_one_out'] is None
    assert all(p['predicted_leave_one_out_n'] is None for p in tr['points'])


def test_estimate_counts_equal_the_bags_read_by_another_reader(outputs, work):
    """``inputs`` equal the bag's metadata.yaml counts; ``outputs`` equal the messages per
    topic in the written log, read with the rosbags reader."""
    import yaml
    from rosbags.rosbag2 import Reader
    for target, bag in (('estimate.json', 'plowing_u650'), ('estimate_tractor.json',
                                                           'mfwd_tractor')):
        _, doc = outputs[target]
        meta = yaml.safe_load((work / 'bags' / bag / 'metadata.yaml').read_text())
        counts = {t['topic_metadata']['name']: t['message_count']
                  for t in meta['rosbag2_bagfile_information']['topics_with_message_count']}
        assert doc['inputs'] == {t: counts[t] for t in doc['inputs']}
        assert sum(doc['inputs'].values()) == sum(counts.values())
        with Reader(work / doc['out']) as r:
            logged = {}
            for c in r.connections:
                logged[c.topic] = logged.get(c.topic, 0) + c.msgcount
        for topic, n in doc['outputs'].items():
            assert logged.get(topic, 0) == n, (target, topic)
        assert doc['bag'] == f'bags/{bag}' and doc['model_error'] is None
    _, doc = outputs['estimate.json']
    ident = doc['soil_identification']
    assert ident['determined'] and ident['passes_seen'] == 9
    assert set(ident['parameters']) == {'soil.cohesion_kpa', 'soil.shear_modulus_m'}
    assert outputs['estimate_tractor.json'][1]['soil_identification'] is None


def test_model_records_by_kind(outputs):
    """A semi-empirical model has its contact patch, a baseline does not; the tractor's
    sweep has a row per slip with both axles."""
    _, doc = outputs['model_all.json']
    assert 'contact_length_m' in doc['models']['elliptic']
    assert 'contact_length_m' not in doc['models']['brixius']
    assert [r['slip'] for r in doc['models']['brixius']['curve']] == pytest.approx(
        [i / 10 for i in range(6)])
    _, tr = outputs['model_tractor.json']
    assert len(tr['vehicle_curve']) == 6 and 'front_net_traction_n' in tr['vehicle_curve'][1]
    assert tr['vehicle']['weight_n'] == pytest.approx(44000.0)


# ------------------------------------------------------------------------ the docs
_MARK = re.compile(r'<!-- generated: (\w+) from `tire-traction ([^`]*)`; '
                   r'test/test_json_contracts.py checks it -->\n```json\n(.*?)\n```', re.S)


def example(doc):
    """The docs' form of a document: a list of objects cut to its first entry, a list of
    numbers or names to its first three, floats rounded to 4 significant digits (still a
    valid document)."""
    if isinstance(doc, dict):
        return {k: example(v) for k, v in doc.items()}
    if isinstance(doc, list):
        keep = 1 if doc and isinstance(doc[0], (dict, list)) else 3
        return [example(v) for v in doc[:keep]]
    if isinstance(doc, float):
        return float(f'{doc:.4g}')
    return doc


def render(x, indent=0):
    """JSON with objects one key a line and lists of scalars on one line."""
    pad = '  ' * (indent + 1)
    if isinstance(x, dict) and x:
        body = ',\n'.join(f'{pad}{json.dumps(k)}: {render(v, indent + 1)}' for k, v in x.items())
        return '{\n' + body + '\n' + '  ' * indent + '}'
    if isinstance(x, list) and x and isinstance(x[0], (dict, list)):
        body = ',\n'.join(pad + render(v, indent + 1) for v in x)
        return '[\n' + body + '\n' + '  ' * indent + ']'
    return json.dumps(x, ensure_ascii=False)


def _examples(outputs):
    """{document name: (command line, rendered example)} of the first run of each."""
    out = {}
    for name, runs in RUNS.items():
        argv = runs[0]
        target = argv[argv.index('--json') + 1]
        out[name] = (' '.join(argv), render(example(outputs[target][1])))
    return out


def regenerate(text, examples):
    """docs/json.md with every generated block replaced by the current example."""
    def repl(m):
        cmd, body = examples[m.group(1)]
        return (f'<!-- generated: {m.group(1)} from `tire-traction {cmd}`; '
                f'test/test_json_contracts.py checks it -->\n```json\n{body}\n```')
    return _MARK.sub(repl, text)


def _doc_files():
    return [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md')),
            REPO / 'bags' / 'README.md', REPO / 'bench' / 'README.md']


def test_docs_examples_are_the_codes_output(outputs):
    """Every generated block in the docs is the current output of its command, and valid;
    docs/json.md has one for every document."""
    examples = _examples(outputs)
    names = set()
    for p in _doc_files():
        for m in _MARK.finditer(p.read_text()):
            name = m.group(1)
            names.add(name) if p == DOC else None
            assert name in examples, f'{p.name}: no command makes a {name!r} example (RUNS)'
            cmd, body = examples[name]
            assert m.group(2) == cmd and m.group(3) == body, \
                f'{p.name}: the {name} example is stale: run python test/test_json_contracts.py'
            assert schemas.errors(json.loads(m.group(3)), name) == [], name
    assert names == set(RUNS), f'docs/json.md examples: {sorted(names)}'


def test_docs_show_no_hand_written_json_and_name_every_version():
    """A ```json block anywhere in the docs is a generated one; docs/json.md's table gives
    each document's current version."""
    for p in _doc_files():
        text = _MARK.sub('', p.read_text())
        assert '```json' not in text, f'{p.relative_to(REPO)}: a JSON example not generated'
    text = DOC.read_text()
    for name in schemas.names():
        assert re.search(rf'^\| `{name}` \|.*\| {schemas.version(name)} \|$', text, re.M), \
            f'docs/json.md: no row for {name} version {schemas.version(name)}'


if __name__ == '__main__':      # regenerate the docs' JSON examples
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        examples = _examples(_run_all(Path(tmp)))
    for doc_file in _doc_files():
        text = doc_file.read_text()
        if _MARK.search(text):
            doc_file.write_text(regenerate(text, examples))
            print(f'{doc_file.relative_to(REPO)}: examples regenerated')
