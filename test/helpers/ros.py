"""rclpy helpers: one Context per test, an executor, bounded waits for conditions.

Nothing is spun without a timeout; waiting is for a condition, never a sleep.  Where a single
best-effort message may be dropped (Fast DDS drops the first samples while discovery settles),
``wait_for(cond, resend=...)`` republishes inside the wait.
"""
import time


class Ros:
    """A Context with an executor and helpers to spin until a condition holds."""

    def __init__(self, context, executor_kind='events'):
        from tire_traction.estimator.node import make_executor
        self.context = context
        self.executor = make_executor(executor_kind, context=context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name='test_node', **kwargs):
        import rclpy
        return self.add(rclpy.create_node(name, context=self.context, **kwargs))

    def spin_until(self, cond, timeout=5.0, step=0.02, resend=None, resend_every=0.2):
        """Spin until ``cond()`` is true; return its last value (False on timeout).

        ``resend``: called every ``resend_every`` seconds while waiting (republish a message
        that a best-effort link may have dropped)."""
        end = time.monotonic() + timeout
        next_resend = time.monotonic() + resend_every
        while True:
            v = cond()
            if v or time.monotonic() > end:
                return v
            if resend is not None and time.monotonic() >= next_resend:
                resend()
                next_resend = time.monotonic() + resend_every
            self.executor.spin_once(timeout_sec=step)

    def spin_for(self, seconds):
        """Spin for a fixed time: only to let something NOT happen (a negative check)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.02, max(0.0, end - time.monotonic())))

    def close(self):
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        for n in reversed(self.nodes):
            try:
                n.destroy_node()
            except Exception:
                pass
        self.nodes = []
