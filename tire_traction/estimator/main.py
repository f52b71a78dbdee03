"""``ros2 run tire_traction estimator`` / ``tire-traction estimator``: the node's ``main``.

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
bad choice, malformed params file, a missing package the configuration needs).
"""

from __future__ import annotations

import signal
import sys

__all__ = ['main']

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
        from .node import run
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


if __name__ == '__main__':
    sys.exit(main())
