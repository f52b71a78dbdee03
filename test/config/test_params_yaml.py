"""Issue 21, params files: non-UTF-8 bytes, a key twice, a name twice, a file without a
section for the node -- refused with one line naming the file and the line, by every reader
(the node is in test/estimator/test_faults.py), and the rcl rules for which section applies
to which node (docs/faults.md, "The node process" and "Model, analysis, commands")."""
from pathlib import Path

import pytest

from tire_traction.cli import calibrate, estimate, model, replay
from tire_traction.config import load_params_file
from tire_traction.config.params_yaml import node_sections, read_params_yaml, section_matches
from tire_traction.errors import ParameterError

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / 'bags' / 'plowing_u650'

DUPLICATE_KEY = ('/**:\n  ros__parameters:\n    soil:\n      k: 55.0\n      n: 1.1\n'
                 '      k: 56.0\n')
NAME_TWICE = '/**:\n  ros__parameters:\n    soil.k: 55.0\n    soil:\n      k: 56.0\n'
#: 'é' in Latin-1 (0xe9) on line 3, at byte offset 41 (counted by hand: 5 + 19 + 17)
NOT_UTF8 = b'/**:\n  ros__parameters:\n    frame_id: caf\xe9\n'
OTHER_NODE = '/some_other_node:\n  ros__parameters:\n    soil.k: 55.0\n'


def _file(tmp_path, name, content):
    f = tmp_path / name
    (f.write_bytes if isinstance(content, bytes) else f.write_text)(content)
    return f


def test_a_key_twice_is_refused_naming_the_key_and_both_lines(tmp_path):
    f = _file(tmp_path, 'dup.yaml', DUPLICATE_KEY)
    with pytest.raises(ParameterError) as e:
        read_params_yaml(f)
    assert str(e.value) == f"params file {f} line 6: duplicate key 'k' (first on line 4)"
    # PyYAML alone keeps the last value silently: the check is ours
    import yaml
    assert yaml.safe_load(DUPLICATE_KEY)['/**']['ros__parameters']['soil']['k'] == 56.0


def test_one_name_in_dotted_and_nested_form_is_refused(tmp_path):
    f = _file(tmp_path, 'twice.yaml', NAME_TWICE)
    with pytest.raises(ParameterError) as e:
        load_params_file(f)
    assert str(e.value) == (f"params file {f} line 5: parameter 'soil.k' given twice "
                            "(also on line 3)")
    assert e.value.name == 'soil.k'


def test_non_utf8_bytes_are_refused_naming_line_and_offset(tmp_path):
    f = _file(tmp_path, 'latin1.yaml', NOT_UTF8)
    assert NOT_UTF8.index(b'\xe9') == 41
    with pytest.raises(ParameterError) as e:
        read_params_yaml(f)
    assert str(e.value) == (f'params file {f} line 3: not UTF-8 text (byte 0xe9 at '
                            'offset 41)')


@pytest.mark.parametrize('section, fqn, applies', [
    ('/**', '/tire_traction_estimator', True),
    ('/**', '/tractor1/left/tire_traction_estimator', True),
    ('tire_traction_estimator', '/tire_traction_estimator', True),     # no slash: root ns
    ('tire_traction_estimator', '/tractor1/tire_traction_estimator', False),
    ('/tire_traction_estimator', '/tire_traction_estimator', True),
    ('/*', '/tire_traction_estimator', True),                          # one part
    ('/*', '/tractor1/tire_traction_estimator', False),
    ('/tractor1/*', '/tractor1/tire_traction_estimator', True),
    ('/tractor1/*', '/tractor2/tire_traction_estimator', False),
    ('/**/tire_traction_estimator', '/tire_traction_estimator', True),  # zero parts
    ('/**/tire_traction_estimator', '/a/b/tire_traction_estimator', True),
    ('/**/tire_traction_estimator', '/a/b/other', False),
    ('/tractor1/tire_traction_estimator', '/tractor1/tire_traction_estimator', True),
    ('/tractor1/tire_traction_estimator', '/tire_traction_estimator', False),
    ('/some_other_node', '/tire_traction_estimator', False),
])
def test_which_section_applies_to_which_node(section, fqn, applies):
    assert section_matches(section, fqn) is applies


def test_wildcard_sections_first_then_the_nodes_own():
    data = {'/tire_traction_estimator': {}, '/**': {}, '/other': {}, '/*': {}}
    assert node_sections(data, '/tire_traction_estimator') == [
        '/**', '/*', '/tire_traction_estimator']


def test_file_without_a_section_for_the_node_names_file_and_its_sections(tmp_path):
    f = _file(tmp_path, 'other.yaml', OTHER_NODE)
    with pytest.raises(ParameterError) as e:
        load_params_file(f, 'tire_traction_estimator')
    assert str(e.value) == (f"params file {f}: no '/**' section and no "
                            "'tire_traction_estimator' section (found: /some_other_node)")


READERS = {
    'model': lambda f, tmp: model.main(['--params', str(f), '--quiet']),
    'replay': lambda f, tmp: replay.main([str(BAG), '--params', str(f), '--quiet']),
    'estimate': lambda f, tmp: estimate.main([str(BAG), '--params', str(f), '--out',
                                              str(tmp / 'est'), '--quiet']),
    'calibrate': lambda f, tmp: calibrate.main([str(BAG), '--params', str(f)]),
}
BAD_FILES = {
    'duplicate key': (DUPLICATE_KEY, "line 6: duplicate key 'k' (first on line 4)"),
    'name twice': (NAME_TWICE, "line 5: parameter 'soil.k' given twice (also on line 3)"),
    'not utf-8': (NOT_UTF8, 'line 3: not UTF-8 text (byte 0xe9 at offset 41)'),
    'no section': (OTHER_NODE, "no '/**' section and no 'tire_traction_estimator' section "
                               '(found: /some_other_node)'),
}


@pytest.mark.parametrize('reader', sorted(READERS))
def test_every_command_refuses_the_bad_params_files_in_one_line(reader, tmp_path, capsys):
    for case, (content, expected) in BAD_FILES.items():
        f = _file(tmp_path, 'bad.yaml', content)
        assert READERS[reader](f, tmp_path) == 2, case
        err = capsys.readouterr().err
        lines = [x for x in err.splitlines() if x.strip()]
        assert len(lines) == 1 and 'Traceback' not in err, (case, err)
        assert lines[0].startswith(f'tire-traction {reader}: error:'), (case, err)
        assert f'params file {f} {expected}'.replace(f'{f} no', f'{f}: no') in lines[0], \
            (case, err)
    assert not (tmp_path / 'est').exists()      # estimate wrote nothing
