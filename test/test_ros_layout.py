"""The ROS way in: `colcon build` of this repository, then `ros2 run`'s look-up.

A colcon workspace under pytest's tmp_path (log, build and install bases all there,
nothing written into the source tree) builds the package straight from the repository
root. Then, in the environment that ``source install/setup.bash`` gives, the real
``ament_index_python`` must find the package, and ros2run's executable search
(``prefix/lib/tire_traction``, an executable file named exactly EXE, exactly one)
must find ``estimator``, ``replay`` and ``play``, each of which answers ``--help``.

ros2cli is not pip-installable here, so ros2run's look-up is replicated (see
``_LOOKUP`` below, after ``ros2run.api.get_executable_path``).
"""
import importlib.util
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec('colcon_core') is None,
    reason='colcon is not importable in this interpreter '
           '(pip install -r requirements.txt installs colcon-core and colcon-ros)')

REPO = Path(__file__).resolve().parents[1]
PKG = 'tire_traction'
ROS2RUN_EXES = ('estimator', 'replay', 'play')
BUILD_TIMEOUT = 45   # s; a build takes ~1.5 s
RUN_TIMEOUT = 20     # s; per --help, rclpy import included

# What `ros2 run PKG EXE` does before exec'ing (ros2run/api/__init__.py): prefix from the
# ament index, then walk prefix/lib/PKG (skipping dot-directories) for executable files.
_LOOKUP = r'''
import json, os, sys
from ament_index_python.packages import get_package_prefix
pkg = sys.argv[1]
prefix = get_package_prefix(pkg)
base = os.path.join(prefix, 'lib', pkg)
found = {}
for dirpath, dirnames, filenames in os.walk(base):
    dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
    for name in sorted(filenames):
        path = os.path.join(dirpath, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            found.setdefault(name, []).append(path)
json.dump({'prefix': prefix, 'base': base, 'found': found}, sys.stdout)
'''


def _clean_env(tmp):
    """The caller's environment minus any ROS/colcon underlay, with a private COLCON_HOME."""
    env = dict(os.environ)
    for var in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'CMAKE_PREFIX_PATH',
                'COLCON_CURRENT_PREFIX', 'COLCON_DEFAULTS_FILE'):
        env.pop(var, None)
    env['COLCON_HOME'] = str(tmp / 'colcon_home')  # no user defaults (e.g. symlink-install)
    env['PYTHONDONTWRITEBYTECODE'] = '1'
    return env


def _run(cmd, *, env, cwd, timeout, what):
    try:
        proc = subprocess.run(cmd, env=env, cwd=cwd, timeout=timeout,
                              stdin=subprocess.DEVNULL, capture_output=True, text=True)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f'{what} timed out after {timeout} s: {cmd}\n'
                    f'stdout: {exc.stdout!r}\nstderr: {exc.stderr!r}')
    return proc


def _colcon(*args):
    return [sys.executable, '-m', 'colcon', *args]


def _version_of(text, pattern, where):
    m = re.search(pattern, text, re.M)
    assert m, f'no version found in {where}'
    return m.group(1)


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Build the package with colcon once; return paths and the sourced environment."""
    ws = tmp_path_factory.mktemp('colcon_ws')
    log, build, install = ws / 'log', ws / 'build', ws / 'install'
    env = _clean_env(ws)
    byproducts = ('build', 'install', 'log', f'{PKG}.egg-info')
    before = {p for p in byproducts if (REPO / p).exists()}

    listing = _run(_colcon('--log-base', os.devnull, 'list', '--base-paths', str(REPO)),
                   env=env, cwd=ws, timeout=BUILD_TIMEOUT, what='colcon list')
    assert listing.returncode == 0, listing.stderr

    proc = _run(_colcon('--log-base', str(log), 'build', '--base-paths', str(REPO),
                        '--build-base', str(build), '--install-base', str(install)),
                env=env, cwd=ws, timeout=BUILD_TIMEOUT, what='colcon build')
    assert proc.returncode == 0, (
        f'colcon build failed (rc {proc.returncode})\n--- stdout ---\n{proc.stdout[-3000:]}'
        f'\n--- stderr ---\n{proc.stderr[-2000:]}')
    after = {p for p in byproducts if (REPO / p).exists()}

    # `source install/setup.bash` (colcon-bash); setup.sh (colcon-core) if bash's is absent.
    setup = install / 'setup.bash'
    if not setup.exists():
        setup = install / 'setup.sh'
    assert setup.exists(), f'colcon wrote no setup script into {install}'
    dump = 'import json, os, sys; json.dump(dict(os.environ), sys.stdout)'
    sourced = _run(['bash', '--noprofile', '--norc', '-c',
                    'set -e; source "$1"; exec "$2" -c "$3"', 'bash',
                    str(setup), sys.executable, dump],
                   env=env, cwd=ws, timeout=RUN_TIMEOUT, what=f'source {setup.name}')
    assert sourced.returncode == 0, f'sourcing {setup} failed:\n{sourced.stderr}'
    ros_env = json.loads(sourced.stdout)

    return {'ws': ws, 'install': install, 'env': ros_env, 'setup': setup,
            'listing': listing.stdout, 'build_out': proc.stdout,
            'new_byproducts': sorted(after - before)}


@pytest.fixture(scope='module')
def lookup(workspace):
    proc = _run([sys.executable, '-c', _LOOKUP, PKG], env=workspace['env'],
                cwd=workspace['ws'], timeout=RUN_TIMEOUT, what='ament index look-up')
    assert proc.returncode == 0, (
        f'ament_index_python could not find {PKG} with AMENT_PREFIX_PATH='
        f"{workspace['env'].get('AMENT_PREFIX_PATH')!r}:\n{proc.stderr}")
    return json.loads(proc.stdout)


def test_colcon_finds_only_this_package(workspace):
    rows = [line.split('\t') for line in workspace['listing'].splitlines() if line.strip()]
    assert [(r[0], Path(r[1]).resolve(), r[2]) for r in rows] == \
        [(PKG, REPO, '(ros.ament_python)')], workspace['listing']


def test_venv_is_colcon_ignored():
    venv = REPO / '.venv'
    if not venv.is_dir():
        pytest.skip('no .venv in the repository (tests run from another interpreter)')
    assert (venv / 'COLCON_IGNORE').is_file(), '.venv/COLCON_IGNORE missing (see Makefile)'
    env = _clean_env(REPO)
    proc = _run(_colcon('--log-base', os.devnull, 'list', '--base-paths', str(venv)),
                env=env, cwd=REPO, timeout=BUILD_TIMEOUT, what='colcon list .venv')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '', f'colcon crawls into .venv:\n{proc.stdout}'


def test_build_writes_nothing_into_the_source_tree(workspace):
    assert workspace['new_byproducts'] == []


def test_install_layout(workspace):
    prefix = workspace['install'] / PKG
    assert (prefix / 'share/ament_index/resource_index/packages' / PKG).is_file()
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    for exe in (*ROS2RUN_EXES, 'tire-traction'):
        assert (prefix / 'lib' / PKG / exe).is_file(), f'lib/{PKG}/{exe} not installed'
    assert not (prefix / 'bin').exists(), 'scripts went to bin/, not lib/PKG (setup.cfg)'
    assert (REPO / 'resource' / PKG).is_file()
    # optional data: whatever the repository has must be installed
    for src, dest in (('bags/plowing_u650', 'bags/plowing_u650'), ('config', 'config')):
        pattern = '*.yaml' if src == 'config' else '*'
        for f in sorted((REPO / src).glob(pattern)):
            if f.is_file():
                assert (prefix / 'share' / PKG / dest / f.name).is_file(), \
                    f'{src}/{f.name} not installed into share/{PKG}/{dest}'


def test_install_has_the_json_schemas(workspace):
    """tire_traction/schemas/*.schema.json are package data: installed beside the modules
    (docs/json.md), each one byte for byte."""
    prefix = workspace['install'] / PKG
    found = {p.name: p for p in prefix.glob(f'lib/python3*/site-packages/{PKG}/schemas/*')}
    source = sorted((REPO / PKG / 'schemas').glob('*.schema.json'))
    assert source, 'no schema in the source tree'
    for f in source:
        assert f.name in found, f'{PKG}/schemas/{f.name} not installed (setup.py package_data)'
        assert found[f.name].read_bytes() == f.read_bytes(), f.name


def test_scripts_interpreter_can_import_rclpy(workspace):
    script = workspace['install'] / PKG / 'lib' / PKG / 'estimator'
    first = script.read_text().splitlines()[0]
    assert first.startswith('#!'), f'no shebang in {script}: {first!r}'
    interpreter = shlex.split(first[2:])
    proc = _run([*interpreter, '-c', 'import rclpy, ament_index_python'],
                env=workspace['env'], cwd=workspace['ws'], timeout=RUN_TIMEOUT,
                what='shebang interpreter import check')
    assert proc.returncode == 0, (
        f'the interpreter of the colcon-built scripts ({first!r}) cannot import rclpy:\n'
        f'{proc.stderr}')


def test_ament_index_finds_the_install_prefix(workspace, lookup):
    assert Path(lookup['prefix']).resolve() == (workspace['install'] / PKG).resolve()


@pytest.mark.parametrize('exe', ROS2RUN_EXES)
def test_ros2_run_executable_help(workspace, lookup, exe):
    paths = lookup['found'].get(exe, [])
    assert len(paths) == 1, (
        f"ros2 run {PKG} {exe}: expected exactly one executable named {exe!r} under "
        f"{lookup['base']}, found {paths} (all: {sorted(lookup['found'])})")
    proc = _run([paths[0], '--help'], env=workspace['env'], cwd=workspace['ws'],
                timeout=RUN_TIMEOUT, what=f'{exe} --help')
    assert proc.returncode == 0, (
        f'{exe} --help exited {proc.returncode}\nstdout: {proc.stdout}\nstderr: {proc.stderr}')
    assert 'usage' in proc.stdout.lower(), f'{exe} --help printed no usage:\n{proc.stdout}'


def test_versions_agree(workspace):
    xml = _version_of((REPO / 'package.xml').read_text(), r'<version>\s*([^<\s]+)', 'package.xml')
    init = _version_of((REPO / PKG / '__init__.py').read_text(),
                       r"^__version__\s*=\s*['\"]([^'\"]+)", f'{PKG}/__init__.py')
    infos = list((workspace['install'] / PKG).glob('lib/python*/site-packages/*.egg-info/PKG-INFO'))
    assert len(infos) == 1, infos
    dist = _version_of(infos[0].read_text(), r'^Version:\s*(\S+)', 'PKG-INFO')
    assert xml == init == dist, f'package.xml {xml}, __init__ {init}, setup.py {dist}'


def test_ros2_run_estimator_answers_a_published_message(workspace, lookup, ros, tmp_path):
    """`ros2 run tire_traction estimator` (the colcon-built script, found by the look-up)
    runs for real: it hears wheel and ground speed over DDS and publishes the slip."""
    import signal

    from geometry_msgs.msg import TwistStamped, Vector3Stamped
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    from tire_traction.analysis.slip import slip_ratio

    exe = lookup['found']['estimator'][0]
    env = dict(workspace['env'])
    for var in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        env[var] = os.environ[var]          # the `ros` fixture's isolated domain
    proc = subprocess.Popen(
        [exe, '--ros-args', '-p', f'log_dir:={tmp_path / "logs"}'], env=env, cwd=tmp_path,
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        node = ros.node('ros2_run_probe')
        pw = node.create_publisher(JointState, '/wheel_speed', qos_profile_sensor_data)
        pg = node.create_publisher(TwistStamped, '/ground_speed', qos_profile_sensor_data)
        got = []
        node.create_subscription(Vector3Stamped, '/tire_traction_estimator/slip',
                                 got.append, 10)
        assert ros.spin_until(lambda: pw.get_subscription_count() >= 1
                              and pg.get_subscription_count() >= 1
                              and node.count_publishers('/tire_traction_estimator/slip') >= 1,
                              RUN_TIMEOUT), 'the ros2-run estimator never appeared on DDS'
        stamp = [0]

        def publish():       # best effort (sensor data): a new pair until one is heard
            stamp[0] += 1
            w = JointState(name=['wheel'], velocity=[2.0])
            w.header.stamp.sec = stamp[0]
            g = TwistStamped()
            g.header.stamp.sec = stamp[0]
            g.twist.linear.x = 1.4
            pw.publish(w)
            pg.publish(g)
        publish()
        assert ros.spin_until(lambda: got, 10.0, resend=publish, resend_every=0.1), \
            'no slip published within 10 s'
        assert got[0].vector.x == pytest.approx(slip_ratio(2.0, 1.4, 0.79)[0])
    finally:
        # the node is up (it answered over DDS, or the test has failed already): SIGINT,
        # then a bounded wait; a process that died before the signal says so
        if proc.poll() is not None:
            rc, out = proc.returncode, '(exited before SIGINT)\n' + \
                proc.communicate()[0].decode(errors='replace')
        else:
            proc.send_signal(signal.SIGINT)
            try:
                out = proc.communicate(timeout=30)[0].decode(errors='replace')
            except subprocess.TimeoutExpired:
                proc.kill()
                out = '(no exit 30 s after SIGINT: killed)\n' + \
                    proc.communicate()[0].decode(errors='replace')
            rc = proc.returncode
    assert rc == 0, out
