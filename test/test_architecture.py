"""The layers of docs/ARCHITECTURE.md, checked on every import statement of the package
(module level and inside functions alike), with the standard library's ast.

* the model imports no config, no I/O, no ROS (numpy and scipy only);
* only the node (``estimator.node``), its entry point (``estimator.main``, inside ``run``) and the
  player (``playback.player``) import rclpy or ROS message packages;
* bagio is storage only (no signals, analysis, estimator);
* no library module imports a CLI module;
* no import cycle between modules;
* no module imports another's private (``_``) name.
"""
import ast
import re
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / 'tire_traction'
ROS = ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'geometry_msgs', 'nav_msgs',
       'diagnostic_msgs', 'rosgraph_msgs', 'builtin_interfaces', 'std_msgs')

#: layer -> the package layers it may import (besides itself and the standard library)
ALLOWED = {
    'errors': set(),
    'resources': set(),
    'schemas': {'errors'},
    'model': {'errors'},
    'config': {'errors', 'model'},
    'bagio': {'errors'},
    'signals': {'errors'},
    'analysis': {'errors', 'model', 'config', 'signals', 'bagio', 'schemas'},
    'synth': {'errors', 'model', 'config', 'signals', 'bagio', 'analysis'},
    'estimator': {'errors', 'model', 'config', 'signals', 'bagio', 'analysis'},
    'playback': {'errors', 'bagio', 'signals'},
    'season': {'errors', 'model', 'config', 'signals', 'bagio', 'analysis', 'field', 'schemas'},
    'field': {'errors', 'model', 'config', 'signals', 'bagio', 'analysis', 'estimator',
              'schemas'},
    'cli': {'errors', 'model', 'config', 'signals', 'bagio', 'analysis', 'synth', 'estimator',
            'playback', 'resources', 'schemas', 'season', 'field'},
}
#: third-party packages a layer may import (besides numpy, scipy and the standard library)
THIRD_PARTY = {
    'model': set(),
    'config': {'yaml'},
    'signals': {'mcap', 'mcap_ros2', 'rosbags'},
    'bagio': {'mcap', 'rosbags', 'yaml', 'zstandard', 'lz4'},
    'analysis': {'tqdm'},
    'schemas': {'jsonschema', 'referencing'},
    'season': {'tqdm', 'yaml', 'mcap', 'matplotlib', 'distributed'},
}
RCLPY_MODULES = {'tire_traction.estimator.node', 'tire_traction.estimator.main',
                 'tire_traction.playback.player'}


def _modules():
    out = {}
    for p in sorted(PKG.rglob('*.py')):
        rel = p.relative_to(PKG.parent).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out['.'.join(parts)] = p
    return out


MODULES = _modules()


def _imports(name, path):
    """Every module an import statement in ``path`` names (absolute names)."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == '__init__.py'
    base = name.split('.') if is_pkg else name.split('.')[:-1]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                head = base[:len(base) - node.level + 1]
                mod = '.'.join(head + ([node.module] if node.module else []))
            else:
                mod = node.module
            found.add(mod)
            for a in node.names:             # `from pkg import module`
                if f'{mod}.{a.name}' in MODULES:
                    found.add(f'{mod}.{a.name}')
    return found


IMPORTS = {n: _imports(n, p) for n, p in MODULES.items()}


def _layer(mod):
    parts = mod.split('.')
    return parts[1] if len(parts) > 1 else ''


def _internal(mods):
    return {m for m in mods if m == 'tire_traction' or m.startswith('tire_traction.')}


@pytest.mark.parametrize('mod', sorted(MODULES))
def test_layer_imports(mod):
    layer = _layer(mod)
    if not layer:                    # tire_traction/__init__.py
        assert not _internal(IMPORTS[mod]) - {'tire_traction'}
        return
    allowed = ALLOWED[layer] | {layer}
    # the package root (its __version__; it imports nothing) is open to every layer
    bad = sorted(m for m in _internal(IMPORTS[mod]) - {'tire_traction'}
                 if _layer(m) not in allowed)
    assert not bad, f'{mod} ({layer}) imports {bad}; allowed layers: {sorted(allowed)}'


@pytest.mark.parametrize('mod', sorted(MODULES))
def test_only_the_node_and_the_player_import_ros(mod):
    ros = sorted(m for m in IMPORTS[mod] if m.split('.')[0] in ROS)
    if mod in RCLPY_MODULES:
        return
    assert not ros, f'{mod} imports {ros}: only {sorted(RCLPY_MODULES)} may'


@pytest.mark.parametrize('layer', sorted(THIRD_PARTY))
def test_third_party_imports_per_layer(layer):
    std = {'numpy', 'scipy'}
    import sys
    std |= set(sys.stdlib_module_names)
    for mod in (m for m in MODULES if _layer(m) == layer):
        ext = {m.split('.')[0] for m in IMPORTS[mod] if not m.startswith('tire_traction')}
        bad = sorted(ext - std - THIRD_PARTY[layer])
        assert not bad, f'{mod} imports {bad}'


def test_no_library_module_imports_a_cli_module():
    for mod, deps in IMPORTS.items():
        if _layer(mod) != 'cli':
            assert not [d for d in _internal(deps) if _layer(d) == 'cli'], mod


def _import_froms(mod):
    """Every ``from X import ...`` statement of module ``mod`` (any depth) with X absolute."""
    path = MODULES[mod]
    base = mod.split('.')[:-1] if path.name != '__init__.py' else mod.split('.')
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            yield node, ('.'.join(base[:len(base) - node.level + 1]
                                  + ([node.module] if node.module else []))
                         if node.level else node.module)


def test_cli_modules_share_helpers_only_through_common():
    """A CLI module takes from another CLI module only its entry point (``main`` / ``run``,
    e.g. the demo running replay); shared argument and report helpers live in
    ``cli.common`` (issue 11: calibrate used replay as a library)."""
    bad = []
    for mod in MODULES:
        if _layer(mod) != 'cli':
            continue
        for node, src in _import_froms(mod):
            if _layer(src) != 'cli' or src in ('tire_traction.cli', 'tire_traction.cli.common'):
                continue
            names = {a.name for a in node.names} - {'main', 'run'}
            if names:
                bad.append(f'{mod} imports {sorted(names)} from {src}')
    assert not bad, bad


def test_no_import_cycle():
    graph = {m: {d for d in _internal(IMPORTS[m]) if d in MODULES and d != m} for m in MODULES}
    # a package's __init__ re-exporting its own modules is not a dependency back
    for m in graph:
        graph[m] = {d for d in graph[m] if not m.startswith(d + '.')}
    index, low, stack, on, sccs = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(sorted(comp))

    for v in graph:
        if v not in index:
            strong(v)
    assert not sccs, f'import cycles: {sccs}'


def test_every_module_is_in_a_layer():
    for mod in MODULES:
        layer = _layer(mod)
        assert layer == '' or layer in ALLOWED, f'{mod}: layer {layer!r} is not in ALLOWED'


def test_no_module_imports_a_private_name_of_another():
    """``from .calibration import _fit`` (issue 22): a name with a leading underscore is its
    module's own; what another module needs is public (named, documented) or moved.  Every
    ``from X import _y`` inside the package, at any depth, whose X is a module of the
    package (importing a public name under a private alias is fine)."""
    bad = []
    for mod in MODULES:
        for node, src in _import_froms(mod):
            if not _internal({src}):
                continue
            for a in node.names:
                if a.name.startswith('_') and not a.name.startswith('__'):
                    bad.append(f'{mod}:{node.lineno} imports {a.name} from {src}')
    assert not bad, bad


# ----------------------------------------------------------------------------- issue 22:
# objects keep their methods, modules keep their private names (AST checks over the package)
TREES = {mod: ast.parse(path.read_text(), str(path)) for mod, path in MODULES.items()}
#: the namedtuple API is public despite its underscore
_NAMEDTUPLE_API = {'_replace', '_asdict', '_fields', '_make', '_field_defaults'}
#: known exceptions, each with its owner; an entry is removed when its code is fixed (a
#: stale entry fails test_the_allow_lists_name_only_what_exists)
GETATTR_PATCHES_ALLOWED: set = set()     # (module, attribute); none left (issue 22)
REPLACEMENTS_ALLOWED = {
    # (module, attribute): rclpy's Subscription.callback is the data attribute rclpy calls;
    # the node's start-up queue (docs/node.md "Start-up") sets it once it is ready
    ('tire_traction.estimator.node', 'callback'),
}


def _methods_by_class():
    """{class name: (method names, base names)} over the package (same-named classes
    merged); properties, static and class methods are not counted as methods."""
    out = {}
    for tree in TREES.values():
        for n in ast.walk(tree):
            if isinstance(n, ast.ClassDef):
                meths = {b.name for b in n.body if isinstance(b, (ast.FunctionDef,
                                                                  ast.AsyncFunctionDef))
                         and not b.decorator_list}
                bases = [ast.unparse(b).split('.')[-1] for b in n.bases]
                m, bs = out.setdefault(n.name, (set(), []))
                m |= meths
                bs += bases
    return out


CLASSES = _methods_by_class()
ALL_METHODS = set().union(*(m for m, _ in CLASSES.values()))


def _methods(cls, seen=()):
    meths, bases = CLASSES.get(cls, (set(), []))
    out = set(meths)
    for b in bases:
        if b not in seen:
            out |= _methods(b, seen + (cls,))
    return out


def _targets(node):
    tg = node.targets if isinstance(node, ast.Assign) else [node.target]
    return [e for x in tg for e in ast.walk(x) if isinstance(e, ast.Attribute)
            and isinstance(e.ctx, ast.Store)]


def _is_self(expr):
    return isinstance(expr, ast.Name) and expr.id in ('self', 'cls')


def _replacements(mod, tree):
    """Where ``mod`` replaces a method at run time: ``self.m = ...`` for a method m of the
    class (or of its package bases); ``obj.m = <function>`` for a method name m of any
    package class; ``setattr`` / ``delattr`` on another object; a write to an object's
    ``__dict__``."""
    bad = []
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        ms = _methods(cls.name)
        for n in ast.walk(cls):
            if isinstance(n, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
                bad += [f'{mod}:{n.lineno}: self.{e.attr} (a method of {cls.name}) replaced'
                        for e in _targets(n) if _is_self(e.value) and e.attr in ms]
    local_defs = {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef,
                                                                   ast.AsyncFunctionDef))}
    for n in ast.walk(tree):
        if isinstance(n, ast.Assign):
            v = n.value
            func = isinstance(v, ast.Lambda) or (isinstance(v, ast.Name) and v.id in local_defs)
            for e in _targets(n):
                if (func and not _is_self(e.value) and e.attr in ALL_METHODS
                        and (mod, e.attr) not in REPLACEMENTS_ALLOWED):
                    bad.append(f'{mod}:{n.lineno}: {ast.unparse(e)} = a function (replaces '
                               f'the method {e.attr} of another object)')
        if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
                and n.func.id in ('setattr', 'delattr') and n.args and not _is_self(n.args[0])):
            bad.append(f'{mod}:{n.lineno}: {n.func.id}({ast.unparse(n.args[0])}, ...)')
        if isinstance(n, ast.Attribute) and n.attr == '__dict__' and not _is_self(n.value):
            bad.append(f'{mod}:{n.lineno}: {ast.unparse(n)} (another object\'s __dict__)')
    return bad


def test_no_object_replaces_methods_at_run_time():
    """Behaviour is chosen at construction (a mode object, a callback attribute the class
    declares), never by replacing a method of oneself or of another object (issue 22: the
    tractor mode did ``self.wheel = self._wheel_tractor``, the soil wiring ``setattr`` on the
    core and ``core.__dict__.pop``)."""
    bad = [b for mod, tree in TREES.items() for b in _replacements(mod, tree)]
    assert not bad, '\n'.join(bad)


def test_no_getattr_initialisation_patches():
    """``getattr(self, 'x', default)`` / ``hasattr(self, 'x')`` means an attribute that may
    not exist yet: initialisation order patched around (issue 22); set it in ``__init__``."""
    bad = []
    for mod, tree in TREES.items():
        for n in ast.walk(tree):
            if not (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.args
                    and _is_self(n.args[0]) and isinstance(n.args[1:2] and n.args[1],
                                                          ast.Constant)):
                continue
            if ((n.func.id == 'getattr' and len(n.args) == 3) or n.func.id == 'hasattr') and \
                    (mod, n.args[1].value) not in GETATTR_PATCHES_ALLOWED:
                bad.append(f'{mod}:{n.lineno}: {ast.unparse(n)}')
    assert not bad, '\n'.join(bad)


def _own_private_names(tree):
    """The private names a module defines itself: its functions, classes, class-level names
    and ``self._x`` attributes (a module may use those on any object of its own classes)."""
    own = set()
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(n.name)
        elif isinstance(n, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            for e in _targets(n):
                own.add(e.attr)
            tg = n.targets if isinstance(n, ast.Assign) else [n.target]
            own.update(x.id for t in tg for x in ast.walk(t) if isinstance(x, ast.Name))
        elif isinstance(n, ast.ClassDef):
            own.update(getattr(s, 'id', '') for s in n.body)
    for n in ast.walk(tree):                      # __slots__ = ("_a", "_b")
        if isinstance(n, ast.Assign) and any(getattr(t, 'id', '') == '__slots__'
                                             for t in n.targets):
            own.update(c.value for c in ast.walk(n.value) if isinstance(c, ast.Constant))
    return {x for x in own if isinstance(x, str) and x.startswith('_')}


def test_no_module_reads_another_modules_private_attributes():
    """``obj._name`` only for a private name the module defines itself (``self``, ``cls``,
    ``super()`` always; issue 22: the soil wiring read thirteen private core attributes).
    Private imports: test_no_module_imports_a_private_name_of_another."""
    bad = []
    for mod, tree in TREES.items():
        own = _own_private_names(tree)
        for n in ast.walk(tree):
            if isinstance(n, ast.Attribute) and n.attr.startswith('_') \
                    and not n.attr.startswith('__'):
                v = n.value
                if _is_self(v) or n.attr in _NAMEDTUPLE_API or n.attr in own:
                    continue
                if isinstance(v, ast.Call) and getattr(v.func, 'id', '') == 'super':
                    continue
                bad.append(f'{mod}:{n.lineno}: {ast.unparse(n)}')
    assert not bad, '\n'.join(bad)


def test_the_allow_lists_name_only_what_exists():
    """Each allow-list entry still names real code (fixed code leaves the list)."""
    src = {mod: MODULES[mod].read_text() for mod in MODULES}
    for mod, name in GETATTR_PATCHES_ALLOWED | REPLACEMENTS_ALLOWED:
        assert mod in src and name in src[mod], (mod, name)
    for mod, name in GETATTR_PATCHES_ALLOWED:
        assert re.search(rf"(getattr|hasattr)\(self, '{name}'", src[mod]), (mod, name)
