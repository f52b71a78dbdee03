"""The documentation stays true to the code: docs/node.md's parameter tables are the output
of ``tire-traction params --markdown`` (regenerate with ``python test/test_docs.py``), and
every test named in README.md's and docs/faults.md's fault tables exists."""
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MARKER = ('<!-- generated: tire-traction params --markdown; '
          'test/test_docs.py checks it is current -->')


def _node_md_parameters():
    text = (REPO / 'docs' / 'node.md').read_text()
    head, sep, tail = text.partition(MARKER)
    assert sep, 'docs/node.md lost its generated-parameters marker'
    return head, tail


def test_node_md_parameter_tables_are_generated_from_the_code():
    from tire_traction.config.catalog import markdown_tables
    _, tail = _node_md_parameters()
    assert tail.strip() == markdown_tables().strip(), \
        'docs/node.md parameters are stale: run python test/test_docs.py'


def _named_tests(doc):
    text = (REPO / doc).read_text()
    return set(re.findall(r'`(test_[\w]+\.py)::(test_\w+)', text)) | {
        (f, t) for f, t in re.findall(r'`(test/[\w/]+\.py)::(test_\w+)', text)}


def test_fault_tables_name_tests_that_exist():
    files = {}
    for p in (REPO / 'test').rglob('test_*.py'):
        files.setdefault(p.name, []).append(p)
        files.setdefault(str(p.relative_to(REPO)), []).append(p)
    for doc in ('README.md', 'docs/faults.md', 'docs/testing.md'):
        named = _named_tests(doc)
        assert named or doc == 'docs/testing.md', f'{doc} names no test'
        for f, name in named:
            assert f in files, f'{doc}: no test file {f}'
            assert any(re.search(rf'def {name}\b', p.read_text()) for p in files[f]), \
                f'{doc}: no {f}::{name}'


if __name__ == '__main__':      # regenerate docs/node.md's parameter tables
    sys.path.insert(0, str(REPO))
    from tire_traction.config.catalog import markdown_tables
    head, _ = _node_md_parameters()
    (REPO / 'docs' / 'node.md').write_text(head + MARKER + '\n\n' + markdown_tables())
    print('docs/node.md parameters regenerated')
