"""``ros2 run tire_traction estimator`` / ``tire-traction estimator``: the node's ``main`` and
its command line (the node itself is :class:`tire_traction.estimator.node.TractionEstimator`).

The entry point installs its SIGINT and SIGTERM handlers before anything else (before rclpy is
even imported), so a signal at any moment, start-up included, ends the node the same way:
the spin loop stops, the MCAP log is closed (readable, ``closed: true``), rclpy shuts down,
exit code 0, no traceback.  systemd, ``docker stop`` and ``ros2 launch`` send SIGTERM; a
terminal sends SIGINT.  A second signal during the shutdown is ignored (the shutdown is
already under way and bounded): once a signal has asked the node to stop, ``main`` sets
SIGINT and SIGTERM to ``SIG_IGN`` on its way out.  Restoring Python's default handlers
there, or leaving a Python handler (which interpreter finalisation resets to ``SIG_DFL``),
turned a second Ctrl-C in the last milliseconds of a clean stop into exit -2 (measured: 1 in 2
stops with the SIGINT 10-50 ms after the SIGTERM).  Without a signal (configuration refused)
the previous handlers are restored.

Exit code 2 with one line on stderr when the configuration is refused (unknown parameter,
bad choice, malformed params file, a missing package the configuration needs):
:func:`refusal_line` says where the refused value came from (``-p`` or ``params file F line
N``, :func:`where_set`).  The ``--ros-args`` sections are read here only for what rcl does not
report well: the params files (:func:`params_files_check`, rcl ignores a file without a
section for the node) and the node's name after remapping (:func:`node_fqn`).

Every import but ``signal`` and ``sys`` is inside the functions: the node's start-up
(docs/node.md, "Start-up") begins with the first line of :func:`main`.
"""

from __future__ import annotations

import signal
import sys
from typing import Iterator, List, Tuple

__all__ = ['main', 'run', 'parse_cli', 'params_files', 'params_files_check', 'node_fqn',
           'where_set', 'refusal_line']

_STOP = []


def _on_signal(signum, frame):
    _STOP.append(signum)


def main(args=None) -> int:
    """Run the node; 0 on SIGINT/SIGTERM (at any moment), 2 when the configuration is
    refused."""
    _STOP.clear()
    prev = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if _STOP:
            return 0
        argv = list(sys.argv if args is None else args)
        if not argv or argv[0].startswith('-'):   # called as main(['--ros-args', ...])
            argv.insert(0, 'estimator')
        return run(argv, lambda: bool(_STOP))
    except SystemExit as exc:
        return int(exc.code or 0)
    except KeyboardInterrupt:        # only if a handler was replaced by someone else
        return 0
    finally:
        if _STOP:
            prev = dict.fromkeys(prev, signal.SIG_IGN)
        for s, h in prev.items():
            try:
                signal.signal(s, h)
            except (TypeError, ValueError):
                pass


def run(argv: List[str], stop) -> int:
    """Spin the node until ``stop()`` is true (main's signal flag); returns the exit code.

    ``argv``: the whole command line (``argv[0]`` the program).  rclpy's own signal handlers
    are off (``SignalHandlerOptions.NO``): a signal only sets the flag, so no callback ever
    runs on a context that is being shut down, and the log is closed in order (drain,
    summary, footer, metadata) before rclpy shuts down.
    """
    from ..config.node import NODE_NAME
    from ..errors import ConfigurationError
    try:
        params_files_check(argv)
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from rclpy.utilities import remove_ros_args
        cli = parse_cli(remove_ros_args(argv)[1:])
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except ConfigurationError as exc:
        print(f'{NODE_NAME}: error: {exc}', file=sys.stderr)
        return 2
    except SystemExit:
        raise
    except Exception as exc:  # rcl's argument errors (RCLInvalidROSArgsError, ...)
        print(f'{NODE_NAME}: error: {str(exc).splitlines()[0]}', file=sys.stderr)
        return 2
    from .node import TractionEstimator, make_executor
    node = None
    executor = None
    try:
        executor = make_executor(cli.executor or _executor_from_args(argv))
        try:
            node = TractionEstimator()
        except ConfigurationError as exc:
            print(refusal_line(exc, argv), file=sys.stderr)
            return 2
        executor.add_node(node)
        while not stop() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    finally:
        if node is not None:
            node.finish()
            node.close_log()
        if executor is not None:
            try:
                executor.shutdown(timeout_sec=1.0)
            except Exception:
                pass
        if node is not None:
            try:
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    return 0


def parse_cli(argv: List[str]):
    """The node's own options (``argv`` without the program and the ``--ros-args``
    sections): an ``argparse.Namespace`` with ``executor`` (None: the parameter's).  A bad
    option raises :class:`~tire_traction.errors.ConfigurationError` (one line, not argparse's
    usage block)."""
    import argparse

    from ..config.node import NODE_PARAMETERS
    from ..errors import ConfigurationError
    class Parser(argparse.ArgumentParser):
        def error(self, message):     # one line (main prints it), not argparse's usage block
            raise ConfigurationError(message)

    p = Parser(
        prog='estimator',
        description='tire_traction estimator node: live slip, predicted/measured net traction '
                    'and tractive efficiency from wheel speed, ground speed and drawbar force; '
                    'MCAP log of all inputs and outputs; /diagnostics. ROS parameters go after '
                    '--ros-args (e.g. --ros-args --params-file config/u650_sandy_loam.yaml '
                    '-p log_dir:=/data/logs). See docs/node.md.',
        epilog='Parameters: ' + ', '.join(list(NODE_PARAMETERS)) + ' and the model parameters '
               '(soil.*, tyre.*, model.*).')
    p.add_argument('--executor', choices=('events', 'single'), default=None,
                   help="override the 'executor' parameter")
    return p.parse_args(argv)


def _executor_from_args(argv: List[str]) -> str:
    """The 'executor' parameter as given by -p executor:=... (default 'events')."""
    from ..config.node import NODE_PARAMETERS
    kind = NODE_PARAMETERS['executor'].default
    for i, a in enumerate(argv[:-1]):
        if a in ('-p', '--param') and argv[i + 1].startswith('executor:='):
            kind = argv[i + 1].split(':=', 1)[1].strip()
    return kind


def _ros_args(argv: List[str]) -> Iterator[Tuple[str, str]]:
    """``(flag, value)`` of each two-part argument inside the ``--ros-args`` sections."""
    in_ros = False
    for i, a in enumerate(argv):
        if a == '--ros-args':
            in_ros = True
        elif a == '--':
            in_ros = False
        elif in_ros and a in ('--params-file', '-p', '--param', '-r', '--remap') and \
                i + 1 < len(argv):
            yield a, argv[i + 1]


def params_files(argv: List[str]) -> List[str]:
    """The ``--params-file FILE`` arguments inside ``--ros-args`` sections."""
    return [v for f, v in _ros_args(argv) if f == '--params-file']


def node_fqn(argv: List[str]) -> str:
    """The node's fully qualified name after the ``__ns`` / ``__node`` remaps of ``argv``
    (``-r __ns:=/tractor1``, ``-r tire_traction_estimator:__node:=est``)."""
    from ..config.node import NODE_NAME
    ns, name = '/', NODE_NAME
    for flag, rule in _ros_args(argv):
        if flag not in ('-r', '--remap') or ':=' not in rule:
            continue
        lhs, value = rule.split(':=', 1)
        target, _, key = lhs.rpartition(':')
        if target and target != NODE_NAME:
            continue
        if key == '__ns':
            ns = value if value.startswith('/') else '/' + value
        elif key in ('__node', '__name'):
            name = value
    return ns.rstrip('/') + '/' + name


def params_files_check(argv: List[str]) -> None:
    """Every params file readable, UTF-8, well-formed YAML without a key twice, with a
    section for this node (``/**``, its name, its fully qualified name or a wildcard that
    matches it); else ConfigurationError naming the file and the line (rcl's own message for
    a malformed file is a parser error without the file's context, and rcl silently ignores a
    file with no section for the node)."""
    files = params_files(argv)
    if not files:
        return
    from ..config.params_yaml import (check_names_once, key_lines, read_params_yaml,
                                      require_node_section)
    from ..errors import ConfigurationError, ParameterError
    fqn = node_fqn(argv)
    for path in files:
        try:
            data, doc = read_params_yaml(path)
            lines = key_lines(doc)
            for section in require_node_section(path, data, fqn, (fqn.rsplit('/', 1)[1], fqn)):
                body = data[section]
                if isinstance(body, dict) and isinstance(body.get('ros__parameters'), dict):
                    check_names_once(path, section, body['ros__parameters'], lines)
        except ParameterError as exc:
            raise ConfigurationError(str(exc)) from None


def where_set(name: str, argv: List[str]) -> str:
    """Where the value of parameter ``name`` came from: ``-p name:=...`` or ``params file F
    line N`` (the last of them in ``argv``, as rcl applies them), or ''."""
    from ..config.params_yaml import parameter_line
    fqn, source = node_fqn(argv), ''
    for flag, value in _ros_args(argv):
        if flag in ('-p', '--param') and value.split(':=', 1)[0] == name:
            source = f'-p {value}'
        elif flag == '--params-file':
            line = parameter_line(value, name, fqn)
            if line is not None:
                source = f'params file {value} line {line}'
    return source


def refusal_line(exc, argv: List[str]) -> str:
    """The one stderr line of a refused configuration (a
    :class:`~tire_traction.errors.ConfigurationError`): the message, and where the value
    came from when a ``-p`` or a params file gave it."""
    from ..config.node import NODE_NAME
    msg = str(exc)
    src = where_set(exc.name, argv) if exc.name else ''
    if src and src not in msg:
        msg = f'{msg} ({src})'
    return f'{NODE_NAME}: error: {msg}'


if __name__ == '__main__':
    sys.exit(main())
