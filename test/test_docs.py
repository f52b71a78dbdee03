"""The documentation stays true to the code: docs/node.md's parameter tables are the output
of ``tire-traction params --markdown`` (regenerate with ``python test/test_docs.py``), every
test named in README.md's and docs/faults.md's fault tables exists, and in README.md,
docs/*.md, bags/README.md and bench/README.md (new pages included, whoever writes them):

* every dotted name resolves: ``tire_traction.*`` to an importable module or attribute, a
  name whose head is a module or a public name of the package (``TractorModel.solve``,
  ``core.EstimatorCore``) to an attribute of one of them, a parameter name (``soil.k``,
  ``axle.{front,rear}.driven``, ``identify.*``) to the parameter contract;
* names are public (no ``_`` component); the two maintainers' maps (docs/faults.md: where
  each fault is handled; docs/testing.md: the mutation survivors) may name private
  functions, which must then exist in the code;
* every path shown (``file.py``, ``test/...``, ``docs/...``, ``tire_traction/...``,
  ``bags/...``, ``bench/...``, ``config/...``, ...) exists;
* every command line shown (``tire-traction SUB ...``, ``ros2 run tire_traction EXE ...``,
  ``ros2 launch tire_traction FILE arg:=...``, ``make TARGET``, ``python -m tire_traction...``)
  names a subcommand, executable, launch argument or target that exists, and its options
  are accepted by that command's argparse parser: parsed, never run (a synopsis's
  ``[...]`` are options, ``a|b`` alternatives, ``...`` repetition); ``-p NAME:=VALUE``
  names a node parameter.
"""
import argparse
import ast
import contextlib
import importlib
import importlib.util
import io
import re
import shlex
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



# ------------------------------------------------------------------- docs that cannot drift
#: the pages checked (new pages in docs/ are found by the glob)
def _pages():
    return [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md')),
            REPO / 'bags' / 'README.md', REPO / 'bench' / 'README.md']


#: maintainers' maps, which may name private functions (that exist)
DEV_PAGES = {'docs/faults.md', 'docs/testing.md'}
#: dotted strings that are not Python names: MCAP custom_data keys the logger writes
NOT_NAMES = {'tire_traction.node', 'tire_traction.source', 'tire_traction.offline',
             'tire_traction.closed', 'tire_traction.error'}
#: files named in the docs that live outside this repository (the upstream ones cited)
EXTERNAL_FILES = {'set_parameters_callback.py'}
#: a key's unit suffix (docs/json.md), not a private name
UNIT_SUFFIXES = {'_n', '_kn', '_m', '_m2', '_m3', '_s', '_ns', '_m_s', '_kpa', '_deg',
                 '_percent', '_pct', '_hz', '_rad_s'}
#: subcommands another page names before they land on main; each is checked as soon as it
#: exists, and is to leave this set then (issue 23's `map` has landed)
PENDING_SUBCOMMANDS = set()
ROOTS = ('test', 'docs', 'tire_traction', 'bench', 'bags', 'config', 'launch', 'mutation',
         'resource')
_SPAN = re.compile(r'(?<!`)`([^`\n]+(?:\n[^`\n]+)?)`(?!`)')
_FENCE = re.compile(r'^```(\w*)\n(.*?)^```', re.S | re.M)
_DOTTED = re.compile(r'(?<![\w.$/-])[A-Za-z_]\w*(?:\.(?:\w+|\{[\w,]+\}|\*))+')
_TT = re.compile(r'(?<![\w./-])tire_traction(?:\.[A-Za-z_]\w*)+(?![\w-])')


def _rel(page):
    return str(page.relative_to(REPO))


def _text(page):
    """The page without its fenced JSON/YAML blocks (data, not names)."""
    return re.sub(r'^```(json|yaml)\n.*?^```', '', page.read_text(), flags=re.S | re.M)


def _spans(text):
    prose = _FENCE.sub('', text)
    return [m.group(1) for m in _SPAN.finditer(prose)]


def _code_blocks(text):
    """(language, body) of the fenced blocks and the indented (4-space) ones."""
    out = [(m.group(1), m.group(2)) for m in _FENCE.finditer(text)]
    prose = _FENCE.sub('', text)
    block = []
    for line in prose.splitlines() + ['']:
        if line.startswith('    ') and (block or not line.lstrip().startswith(('|', '-', '*'))):
            block.append(line[4:])
        else:
            if block:
                out.append(('', '\n'.join(block)))
            block = []
    return out


# ----------------------------------------------------------------------------- names
def _modules():
    """Every module of the package: {dotted name: module}."""
    mods = {}
    for p in sorted((REPO / 'tire_traction').rglob('*.py')):
        parts = list(p.relative_to(REPO).with_suffix('').parts)
        if parts[-1] == '__main__':
            continue
        if parts[-1] == '__init__':
            parts = parts[:-1]
        name = '.'.join(parts)
        mods[name] = importlib.import_module(name)
    return mods


_CACHE = {}


def _package():
    if not _CACHE:
        mods = _modules()
        heads = {}
        for name, mod in mods.items():
            short = heads.setdefault(name.rsplit('.', 1)[-1], [])
            short.append(mod)
            for attr in getattr(mod, '__all__', ()):
                if hasattr(mod, attr):
                    heads.setdefault(attr, []).append(getattr(mod, attr))
                    if isinstance(getattr(mod, attr), type):   # `node.publishers`: an
                        short.append(getattr(mod, attr))      # instance of its class
        from tire_traction.config.catalog import parameter_rows
        source = '\n'.join(p.read_text() for p in (REPO / 'tire_traction').rglob('*.py'))
        _CACHE.update(mods=mods, heads=heads, params={r.name for r in parameter_rows()},
                      source=source)
    return _CACHE


def _has(obj, name):
    """``obj.name`` exists: an attribute, a dataclass field or an annotated / ``self.``
    attribute of a class."""
    if hasattr(obj, name):
        return True
    if isinstance(obj, type):
        import inspect
        for k in obj.__mro__:
            if name in getattr(k, '__annotations__', {}) or \
                    name in getattr(k, '__dataclass_fields__', {}):
                return True
            try:
                src = inspect.getsource(k)
            except (OSError, TypeError):
                continue
            if re.search(rf'\bself\.{re.escape(name)}\s*[:=]', src):
                return True
        if issubclass(obj, BaseException) and re.search(   # set on a raised instance
                rf'\w\.{re.escape(name)}\s*=', _package()['source']):
            return True
    return False


def _resolves(obj, rest):
    for part in rest:
        if not _has(obj, part):
            return False
        try:
            obj = getattr(obj, part)
        except AttributeError:          # an instance attribute of a class: stop here
            return True
    return True


def _expand(name):
    """``axle.{front,rear}.driven`` -> both names."""
    m = re.search(r'\{([\w,]+)\}', name)
    if not m:
        return [name]
    return [n for alt in m.group(1).split(',')
            for n in _expand(name[:m.start()] + alt + name[m.end():])]


def _is_parameter(name, params):
    for n in _expand(name):
        if '*' in n:
            head = n.split('*')[0]
            if not any(p.startswith(head) for p in params):
                return False
        elif n not in params:
            return False
    return True


def _name_problem(name, pkg):
    """Why the dotted ``name`` does not resolve (None: it does, or it is no Python name of
    this package)."""
    name = name.rstrip('.')
    if name in NOT_NAMES or '.' not in name:
        return None
    if _is_parameter(name, pkg['params']):
        return None
    if re.search(r'\.(py|md|yaml|yml|json|mcap|db3|png|csv|toml|cfg|txt|xml|html|zstd|bash|sh)$',
                 name):
        return None                      # a file name: the path check's
    if name.endswith('.*') and name.startswith('tire_traction'):
        name = name[:-2]                 # `tire_traction.*`: the package, any name in it
    parts = name.split('.')
    if parts[0] == 'tire_traction':
        for i in range(len(parts), 0, -1):
            mod = '.'.join(parts[:i])
            if mod in pkg['mods']:
                return None if _resolves(pkg['mods'][mod], parts[i:]) else \
                    f'{".".join(parts[i:])} is not in {mod}'
        return 'no such module'
    if '{' in name or '*' in name:
        return 'not a parameter name'
    cands = pkg['heads'].get(parts[0])
    if not cands:
        return None                      # not a name of this package (a message field, ...)
    if any(_resolves(c, parts[1:]) for c in cands):
        return None
    return f'{".".join(parts[1:])} is not an attribute of any {parts[0]}'


def _names(page):
    """The dotted names of ``page``: ``tire_traction.*`` anywhere; a code span that is one
    name (``TractorModel.solve``, ``identify.*``, ``core.EstimatorCore()``; a span of code
    such as ``cut = config.trim_s * 1e9`` names locals); in a Python block, the names it
    imports from the package, as ``tire_traction.<module>.<name>``."""
    text = _text(page)
    found = set(_TT.findall(text))
    for span in _spans(text):
        m = re.fullmatch(r'(\S+?)(?:\(.*\))?', span.strip())
        if m and _DOTTED.fullmatch(m.group(1)):
            found.add(m.group(1))
    for lang, body in _code_blocks(text):
        if lang != 'python':
            continue
        imported = {}
        for mod, names in re.findall(r'^from (tire_traction[\w.]*) import ([\w, ]+)$', body,
                                     re.M):
            imported.update({n.strip(): f'{mod}.{n.strip()}' for n in names.split(',')})
        for m in _DOTTED.finditer(body):
            head, _, rest = m.group(0).partition('.')
            if head in imported:
                found.add(f'{imported[head]}.{rest}')
    return found


def test_docs_name_names_that_exist():
    pkg = _package()
    bad = []
    for page in _pages():
        for name in sorted(_names(page)):
            if any(part.startswith('_') and not part.startswith('__')
                   for part in name.split('.')):
                continue                 # the privacy test's
            why = _name_problem(name, pkg)
            if why:
                bad.append(f'{_rel(page)}: `{name}`: {why}')
    assert not bad, '\n'.join(bad)


def _private_defined():
    """Private names defined in the code (functions, classes, attributes, constants)."""
    out = set()
    for root in ('tire_traction', 'test', 'bench', 'mutation'):
        for p in (REPO / root).rglob('*.py'):
            for n in ast.walk(ast.parse(p.read_text())):
                if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    out.add(n.name)
                elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
                    out.add(n.id)
                elif isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store):
                    out.add(n.attr)
    return {n for n in out if n.startswith('_')}


def test_docs_name_public_names_only():
    """A private name (``_latency``, ``core._dispatch``) belongs in no user's page; the
    maintainers' maps may name one that exists in the code."""
    defined = _private_defined()
    bad = []
    for page in _pages():
        text = _text(page)
        names = set()
        for span in _spans(text):
            for m in re.finditer(r'(?<![\w./$\[-])(?:[A-Za-z]\w*\.)*_[A-Za-z]\w*', span):
                if m.group(0) not in UNIT_SUFFIXES:
                    names.add(m.group(0))
        for name in sorted(names):
            private = [p for p in name.split('.') if p.startswith('_')]
            if '.' not in name and name not in defined:
                continue                 # `_ci95_low`: a suffix, not a name of the code
            if _rel(page) in DEV_PAGES:
                gone = [p for p in private if p not in defined]
                if gone:
                    bad.append(f'{_rel(page)}: `{name}`: {", ".join(gone)} is not in the code')
            else:
                bad.append(f'{_rel(page)}: `{name}` is private (docs name public names only)')
    assert not bad, '\n'.join(bad)


def test_docstrings_name_modules_that_exist():
    """The package's docstrings and comments name ``tire_traction.*`` modules and attributes
    that exist (no old flat path such as ``tire_traction.params``), in prose and in
    ``:mod:`` / ``:func:`` / ``:class:`` references alike."""
    import tokenize
    pkg = _package()
    bad = []
    for p in sorted((REPO / 'tire_traction').rglob('*.py')):
        tree = ast.parse(p.read_text())
        docs = [ast.get_docstring(n) or '' for n in ast.walk(tree) if isinstance(
            n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))]
        with open(p, 'rb') as fh:
            docs += [t.string for t in tokenize.tokenize(fh.readline)
                     if t.type == tokenize.COMMENT]
        text = '\n'.join(docs)
        names = set(_TT.findall(text)) | {
            n for n in re.findall(r':(?:mod|func|class|meth|attr|data|exc):`~?([\w.]+)`', text)
            if n.startswith('tire_traction.')}
        for name in sorted(names):
            why = _name_problem(name, pkg)
            if why:
                bad.append(f'{p.relative_to(REPO)}: {name}: {why}')
    assert not bad, '\n'.join(bad)


# ----------------------------------------------------------------------------- paths
_PATH = re.compile(r'(?<![\w./~$<-])((?:' + '|'.join(ROOTS) + r')/[\w./-]*|'
                   r'(?:[\w-]+/)*[\w.-]+\.py)(?![\w/<*{-])')
_FILES = {}


def _repo_files():
    if not _FILES:
        for p in REPO.rglob('*'):
            rel = p.relative_to(REPO)
            if rel.parts[0] in ('.venv', '.git', 'build', 'install', 'log') or \
                    any(x.endswith('.egg-info') or x == '__pycache__' for x in rel.parts):
                continue
            _FILES.setdefault(p.name, []).append(rel)
    return _FILES


def _path_problem(path, page):
    path = path.rstrip('.,;:')
    if not path or '<' in path or '*' in path:
        return None
    here = page.parent
    for base in (REPO, here, REPO / 'tire_traction'):
        if (base / path).exists():
            return None
    if '/' not in path:
        return None if path in _repo_files() or path in EXTERNAL_FILES else 'no such file'
    tail = Path(path)
    if path.split('/')[0] not in ROOTS and any(
            rel.parts[-len(tail.parts):] == tail.parts
            for rel in _repo_files().get(tail.name, ())):
        return None                      # e.g. estimator/core.py, beside its package
    return 'no such file or directory'


def test_docs_paths_exist():
    bad = []
    for page in _pages():
        text = _text(page)
        for m in _PATH.finditer(text):
            why = _path_problem(m.group(1), page)
            if why:
                bad.append(f'{_rel(page)}: {m.group(1)}: {why}')
    assert not bad, '\n'.join(sorted(set(bad)))


# ----------------------------------------------------------------------------- commands
def _lines(body):
    """The logical lines of a code block: continuations (a trailing backslash, or a more
    indented line starting with an option or ``[``) joined, comments dropped."""
    out = []
    for raw in body.splitlines():
        line = re.sub(r'(^|\s)#\s.*$', '', raw).rstrip()
        if not line.strip():
            continue
        cont = out and (out[-1].endswith('\\') or (
            len(raw) - len(raw.lstrip()) > 0 and line.lstrip()[:1] in ('[', '-')
            and not line.lstrip().startswith('- ')))
        if cont:
            out[-1] = out[-1].rstrip('\\') + ' ' + line.strip()
        else:
            out.append(line.strip())
    return out


_CMD = re.compile(r'(?:^|(?<=\s)|(?<=&&)|(?<=;))((?:\S*/)?(?:tire-traction|estimator|replay|'
                  r'estimate|play)\s.*|ros2 (?:run|launch) tire_traction\b.*|make(?:\s.*)?|'
                  r'(?:python3?|\S*/python) -m tire_traction\S*.*)$')


def _commands(page):
    """(command, full) of every command line of ``page``: from the code blocks (full: the
    whole line must parse) and the code spans (a mention in the prose: the command and the
    options it names must exist)."""
    text = _text(page)
    cands = []
    for lang, body in _code_blocks(text):
        if lang in ('', 'bash', 'sh', 'console', 'shell', 'text'):
            cands += [(line, True) for line in _lines(body)]
    for span in _spans(text):
        span = ' '.join(span.split())
        if re.match(r'(tire-traction|ros2 run tire_traction|ros2 launch tire_traction|make)'
                    r'(\s|$)', span):
            cands.append((span, False))
    out = []
    for line, full in cands:
        line = line.lstrip('$ ')
        for part in re.split(r'\s+(?:&&|;|\|)\s+', line):
            part = re.sub(r'^(?:[A-Z_]+=\S*\s+)+', '', part.strip())
            m = _CMD.match(part)
            if m and not part.startswith(('estimator', 'replay', 'estimate', 'play')) and \
                    not re.match(r'\S*tire-traction \S+:', part):      # a program's output
                out.append((m.group(1), full))
    return out


def _argv(words):
    """A synopsis's words as an argv: ``[`` ``]`` dropped, ``...`` dropped, ``a|b`` -> a,
    ``<placeholder>`` -> x; ``[run options]`` (words, no option) dropped, and the words of
    ``[replay's run options: --trim ...]`` before the colon."""
    text = re.sub(r"\[[a-z][^\]:-]*:\s*", '[', ' '.join(words))   # [run options: --trim ...]
    words = re.sub(r"\[[a-z][^\]-]*\]", '', text).split()
    out = []
    for w in words:
        w = w.replace('[', '').replace(']', '')
        if w in ('...', '…') and out and out[-1].startswith('--'):
            out.append('X')              # `--wheel-topic ...`: some value (a metavar)
            continue
        if w in ('', '...', '…') or w.endswith('...') and not w.strip('.'):
            continue
        w = re.sub(r'<[^>]*>', 'x', w)
        if '|' in w:
            w = w.split('|')[0]
        if w.endswith('...'):
            w = w[:-3]
        if w:
            out.append(w)
    return out


class _Parsed(Exception):
    pass


def _placeholders(parser, args):
    """A synopsis's metavars (``--rolling-radius M``, ``--model M``) as values the option
    takes: its first choice, or 1 for a number."""
    out = list(args)
    actions = {o: a for a in parser._actions for o in a.option_strings}
    for i in range(1, len(out)):
        a = actions.get(out[i - 1])
        if a is None or not re.fullmatch(r'[A-Z][A-Z0-9_/%|]*', out[i]) or a.nargs == 0:
            continue
        if a.choices:
            out[i] = str(list(a.choices)[0])
        elif callable(a.type):
            lo = getattr(a.type, 'lo', None)        # cli.common.Number: its lower bound
            for v in ('1', f'{lo:g}' if lo is not None else '1'):
                try:
                    a.type(v)
                    out[i] = v
                    break
                except (ValueError, TypeError, argparse.ArgumentTypeError):
                    pass
    return out


def _parse_problem(main, argv, monkeypatch, full=True):
    """Run ``main(argv)`` up to its first argparse parse: None if the parser accepted the
    options, else argparse's message.  Nothing after the parse runs.  ``full=False``: only
    the options named must be the parser's (a mention in the prose)."""
    real = argparse.ArgumentParser.parse_known_args

    def parse(self, args=None, namespace=None):
        args = _placeholders(self, list(argv if args is None else args))
        if not full:
            known = {o for a in self._actions for o in a.option_strings}
            unknown = [w for w in argv if w.startswith('-') and w.split('=')[0] not in known
                       and w not in ('--ros-args', '--', '-p', '-r')]
            raise _Parsed([f'unknown option(s) {", ".join(unknown)}'] if unknown else None)
        _ns, extra = real(self, args, namespace)
        raise _Parsed([f'unrecognized arguments: {" ".join(extra)}'] if extra else None)
    err = io.StringIO()
    with monkeypatch.context() as mp:
        mp.setattr(argparse.ArgumentParser, 'parse_known_args', parse)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                rc = main(list(argv))
        except _Parsed as p:
            return p.args[0]
        except SystemExit as exc:
            rc = exc.code
    if rc in (0, None):
        return None                      # --help
    return err.getvalue().strip().splitlines()[-1:] or [f'exit {rc} before parsing']


def _ros_args_problem(words, params):
    """``--ros-args`` sections: ``-p NAME:=VALUE`` must name a parameter."""
    bad = []
    for i, w in enumerate(words):
        if w == '-p' and i + 1 < len(words):
            name = words[i + 1].split(':=')[0]
            if name not in params and name != 'use_sim_time':
                bad.append(f'-p {name}: no such parameter')
    return bad


def _entry_points():
    text = (REPO / 'setup.py').read_text()
    return dict(re.findall(r"'([\w-]+) = ([\w.]+:\w+)'", text))


def _command_problems(cmd, monkeypatch, full=True):
    from tire_traction.cli.main import SUBCOMMANDS
    pkg = _package()
    try:
        words = shlex.split(cmd)
    except ValueError:                   # an apostrophe in a synopsis ("replay's options")
        words = cmd.split()
    if words[-1] in ('...', '…'):
        full = False                     # `ros2 run tire_traction replay BAG ...`
    head = words[0]
    if any(re.fullmatch(r'[A-Z][A-Z_]*', w) for w in words[1:4] if not w.startswith('-')) \
            and re.fullmatch(r'(\S*tire-traction|ros2 run tire_traction|make) [A-Z][A-Z_]*',
                             ' '.join(words[:4 if head == 'ros2' else 2])):
        return []                        # `tire-traction SUB ...`: the form, not a command
        targets = set(re.findall(r'^([\w-]+):', (REPO / 'Makefile').read_text(), re.M))
        wanted = [w for w in words[1:] if '=' not in w and not w.startswith('-')]
        return [f'make {t}: no such target' for t in wanted if t not in targets]
    if head.startswith(('python', '/')) or head.endswith('/python'):
        mod = words[words.index('-m') + 1]
        try:
            m = importlib.import_module(mod)
        except ImportError:
            return [f'python -m {mod}: no such module']
        runnable = importlib.util.find_spec(mod + '.__main__') is not None if hasattr(
            m, '__path__') else '__main__' in Path(m.__file__).read_text()
        return [] if runnable else [f'python -m {mod}: not runnable']
    if head == 'ros2':
        if words[1] == 'launch':
            f = REPO / 'launch' / words[3]
            if not f.is_file():
                return [f'no launch file {words[3]}']
            declared = set(re.findall(r"DeclareLaunchArgument\(\s*'(\w+)'", f.read_text()))
            return [f'{a}: not an argument of {words[3]}' for a in
                    (w.split(':=')[0] for w in words[4:] if ':=' in w) if a not in declared]
        exe, rest = words[3], words[4:]
        eps = _entry_points()
        if exe not in eps:
            return [f'ros2 run tire_traction {exe}: no such executable ({", ".join(eps)})']
        if exe == 'tire-traction':
            head, words = 'tire-traction', ['tire-traction', *rest]
        else:
            target = eps[exe]
            if target.startswith('tire_traction.estimator.main'):
                return _ros_args_problem(rest, pkg['params'])
            mod, func = target.split(':')
            why = _parse_problem(getattr(importlib.import_module(mod), func),
                                 _argv(rest), monkeypatch, full)
            return [f'{exe}: {why}'] if why else []
    if head.endswith('tire-traction'):
        if len(words) < 2:
            return []
        sub, rest = words[1], words[2:]
        if sub.startswith('-'):
            return []
        if sub not in SUBCOMMANDS:
            return [] if sub in PENDING_SUBCOMMANDS else \
                [f'tire-traction {sub}: no such subcommand']
        if sub == 'estimator':
            return _ros_args_problem(rest, pkg['params'])
        main = importlib.import_module(SUBCOMMANDS[sub][0]).main
        why = _parse_problem(main, _argv(rest), monkeypatch, full)
        return [f'{why}'] if why else []
    return []


def test_docs_command_lines_exist_and_parse(monkeypatch):
    bad, seen = [], 0
    for page in _pages():
        for cmd, full in _commands(page):
            seen += 1
            for why in _command_problems(cmd, monkeypatch, full):
                bad.append(f'{_rel(page)}: {cmd}\n    {why}')
    assert seen > 50
    assert not bad, '\n'.join(bad)


if __name__ == '__main__':      # regenerate docs/node.md's parameter tables
    sys.path.insert(0, str(REPO))
    from tire_traction.config.catalog import markdown_tables
    head, _ = _node_md_parameters()
    (REPO / 'docs' / 'node.md').write_text(head + MARKER + '\n\n' + markdown_tables())
    print('docs/node.md parameters regenerated')
