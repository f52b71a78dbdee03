"""One harness for the tests that drive :class:`~tire_traction.estimator.core.EstimatorCore`
directly (no ROS): a core whose emitters record what it emitted, fed ``(kind, CDR bytes,
t_ns)`` events, kind ``'w'`` | ``'g'`` | ``'f'`` | ``'p'`` (wheel, ground, force, position).
The test files subclass it for their own parameters and readers of ``out``."""
from tire_traction.estimator.core import EstimatorCore


class CoreRun:
    """``out[key]``: what output ``key`` emitted, ``[(stamp_ns, receipt_ns, *values)]``.

    ``clock_s``: the core's clock held at this value [s]; None: the clock follows the
    receipt time of the event fed last (``now[0]`` [s])."""

    def __init__(self, params, outputs, clock_s=None):
        self.out = {k: [] for k in outputs}
        self.now = [0.0]
        emit = {k: (lambda lst: lambda *a: lst.append(a))(self.out[k]) for k in outputs}
        self.core = EstimatorCore(params, emit, clock=(lambda: self.now[0]) if clock_s is None
                                  else (lambda: clock_s))

    def feed(self, events, latency_ns: int = 0):
        """Each event's message received at its t + ``latency_ns``."""
        c = self.core
        h = {'w': c.wheel, 'g': c.ground, 'f': c.force, 'p': c.position}
        for kind, data, t in events:
            rx = t + latency_ns
            self.now[0] = rx / 1e9
            h[kind](data, rx)
        return self
